"""Loading a procedure: check everything against the rig and the sensor, and flatten it into a Plan.

Resolution walks the steps once with the parameters' values, unrolling ``repeat``/``for_each``,
inlining ``include``, and keeping track of what each instrument would be doing (table height,
chamber temperature) so that durations, travel limits and temperature limits are known before
anything moves. It collects every problem it finds, each at its ``file:line:column``, and raises
them together. The parts: rig/procedure/resolution.py (shared state and diagnostics),
parameters.py (values and ``{name}`` substitution), expansion.py (files and structure),
plain_steps.py and instrument_steps.py (the steps; instrument kinds plan their own, rig/kinds/),
references.py (reference equipment).
"""

from __future__ import annotations

from datetime import date
from pathlib import Path
from typing import Any

from rig.config import RigConfig, SensorSpec
from rig.procedure.expansion import Expansion, include_roots
from rig.procedure.parameters import display_value, parse_overrides
from rig.procedure.plan import Plan
from rig.procedure.resolution import Stop
from rig.procedure.schema import convert_parameter
from rig.yaml_source import Diagnostic, DiagnosticError, Mark, SourceDoc


def load_plan(
    path: str | Path,
    rig: RigConfig,
    *,
    rig_doc: SourceDoc | None = None,
    sensor: SensorSpec | None = None,
    overrides: dict[str, tuple[Any, Mark, bool]] | None = None,
    today: date | None = None,
) -> Plan:
    """Resolve the procedure at ``path`` into a Plan, or raise DiagnosticError with every problem."""
    path = Path(path)
    r = Expansion(rig=rig, rig_doc=rig_doc, sensor=sensor, today=today or date.today())
    header = None
    try:
        r.roots = include_roots(path, rig, rig_doc)
        header = r.resolve_file(path, overrides or {})
        r.check_references()
    except Stop:
        pass
    except RecursionError:
        # the per-file limits bound each file's nesting; includes inside deep nesting can still add up
        r.diagnostics.append(Diagnostic(Mark(str(path), 1, 1), "the procedure nests too deeply to resolve "
                                        "(includes inside nested steps, many files deep); flatten it"))
    except (OSError, ValueError) as exc:
        r.diagnostics.append(Diagnostic(Mark(str(path), 1, 1), f"cannot read the procedure: {exc}"))
    if r.diagnostics or header is None:
        if not r.diagnostics:  # pragma: no cover - resolve_file always explains a None
            r.error(Mark(str(path), 1, 1), "procedure could not be loaded")
        raise DiagnosticError(r.diagnostics)
    params: dict[str, str] = {}
    doc_params = header.parameters
    ov = overrides or {}
    for name, spec in doc_params.items():
        raw = ov[name][0] if name in ov else spec.default
        try:
            params[name] = display_value(convert_parameter(spec, raw, from_text=name in ov))
        except ValueError:  # pragma: no cover - already reported
            params[name] = str(raw)
    return Plan(
        procedure=header.procedure,
        title=header.title,
        revision=str(header.revision),
        source=str(path),
        rig=rig.name,
        sensor=sensor.serial if sensor else None,
        parameters=params,
        requires=list(header.requires),
        references=sorted(r.references_used),
        actions=r.actions,
    )


__all__ = ["load_plan", "parse_overrides"]
