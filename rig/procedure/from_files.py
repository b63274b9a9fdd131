"""A plan from its files: the rig file, the sensor inventory, the procedure and ``--set`` overrides.

One resolver for ``rig validate``, ``rig run`` and the TUI's procedure screen, so each reports the
same problems in the same words; every problem of every file is collected before it gives up.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from rig.config import SensorSpec, load_rig_doc, load_sensors
from rig.diagnostics import option_mark
from rig.procedure.plan import Plan
from rig.procedure.resolver import load_plan, parse_overrides
from rig.yaml_source import Diagnostic, DiagnosticError


def resolve_files(procedure: Path, rig_path: Path, *, sensors: Path, sensor: str | None,
                  overrides: Sequence[str]) -> tuple[Plan, SensorSpec | None]:
    """Load rig, sensor and procedure; raises DiagnosticError with every problem found."""
    diagnostics: list[Diagnostic] = []
    rig = rig_doc = None
    try:
        rig, rig_doc = load_rig_doc(rig_path)
    except DiagnosticError as exc:
        diagnostics.extend(exc.diagnostics)
    spec = None
    if sensor:
        try:
            spec = load_sensors(sensors).get(sensor)
        except DiagnosticError as exc:
            diagnostics.extend(exc.diagnostics)
        except KeyError as exc:
            diagnostics.append(Diagnostic(option_mark("--sensor"), str(exc.args[0])))
    try:
        values = parse_overrides(list(overrides))
    except DiagnosticError as exc:
        diagnostics.extend(exc.diagnostics)
        values = {}
    if rig is None:
        raise DiagnosticError(diagnostics)
    try:
        plan = load_plan(procedure, rig, rig_doc=rig_doc, sensor=spec, overrides=values)
    except DiagnosticError as exc:
        raise DiagnosticError([*diagnostics, *exc.diagnostics]) from exc
    if diagnostics:
        raise DiagnosticError(diagnostics)
    return plan, spec
