"""A run's procedure as the certificate lists it: its parameters, and where they deviate from the
procedure file's defaults or from the reference method's values."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from rig.certificate.model import ProcedureRun
from rig.run_dir import RunDir
from rig.yaml_source import DiagnosticError, load_yaml

#: parameters that say who and when, not how: never a deviation from the method
_ADMINISTRATIVE = ("customer", "received")


def _defaults(procedure_file: str, base: Path, key: str = "default") -> dict[str, str]:
    """The procedure file's parameter defaults (or, ``key="reference"``, the reference method's values)
    as text; none when the file is gone or is no procedure (it is read within the procedure files'
    limits)."""
    if not procedure_file:
        return {}
    for cand in (Path(procedure_file), base / procedure_file):
        if cand.is_file():
            try:
                doc = load_yaml(cand).data
            except DiagnosticError:
                return {}
            params = doc.get("parameters") if isinstance(doc, dict) else None
            if not isinstance(params, dict):
                return {}
            return {k: _as_text(v[key]) for k, v in params.items()
                    if isinstance(v, dict) and v.get(key) is not None}
    return {}


def run_parameter(runs: list[RunDir], name: str, pick: Callable[[list[str]], str]) -> str | None:
    """A parameter the runs' procedures declare (``customer``, ``received``), where given: ``pick`` of the
    runs' values (the earliest receipt date)."""
    values = [str(v).strip() for r in runs if (v := r.plan().parameters.get(name)) is not None and str(v).strip()]
    return pick(values) if values else None


def _as_text(value: object) -> str:
    """A parameter value as the plan records it: lists comma-separated (the --set form)."""
    if isinstance(value, list | tuple):
        return ",".join(str(v) for v in value)
    return str(value)


def _same(a: str, b: str) -> bool:
    # '20 degC,25 degC' and '20 degC, 25 degC' are the same value, and so are 0 and 0.0
    x, y = "".join(a.split()), "".join(b.split())
    if x == y:
        return True
    try:
        return float(x) == float(y)
    except ValueError:
        return False


def procedure_run(run: RunDir, repo: Path, status: str) -> ProcedureRun:
    """The run's procedure, parameters and deviations, and the hash of its ``procedure.yaml``."""
    plan, meta = run.plan(), run.meta()
    params = {k: _as_text(v) for k, v in plan.parameters.items()}
    defaults = _defaults(meta.procedure_file, repo)
    dev = [f"{k} = {v} (default {defaults[k]})" for k, v in params.items()
           if k in defaults and not _same(defaults[k], v) and k not in _ADMINISTRATIVE]
    reference = _defaults(meta.procedure_file, repo, key="reference")
    dev += [f"{k} = {v} (reference method: {reference[k]})" for k, v in params.items()
            if k in reference and not _same(reference[k], v)]
    return ProcedureRun(run_id=run.run_id, procedure=plan.procedure, title=plan.title,
                        revision=plan.revision, status=status, parameters=params, deviations=dev,
                        sha256=run.plan_sha256())
