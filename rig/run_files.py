"""Checking a run directory before ``rig resume`` touches it: every file it needs, read and validated.

A run directory is written by Sixcal, but it may be damaged (a disk filling up, a hand edit, a copy
that missed a file). Resume refuses such a directory with the file and place of the problem and
exit 2, before the index row or the journal is touched. The files are read as untrusted input
(:mod:`rig.run_input`): inside the run, regular, bounded.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pydantic import ValidationError

from rig.config import load_rig_doc, load_sensors
from rig.procedure.plan import Plan
from rig.run_input import RUN_PLAN_LIMITS, RunFileError, RunMeta, inside, load_meta, load_run_yaml
from rig.yaml_source import Diagnostic, DiagnosticError, Mark, load_yaml, validate_model


def load_run_plan(run_dir: Path) -> Plan:
    """The run's own ``procedure.yaml`` as its Plan; any problem a RunFileError at its place.

    Read with the fast loader (no aliases, bounded depth and size); only a plan that does not
    validate is read again the slow way, for the line and column of the damage.
    """
    data = load_run_yaml(run_dir, "procedure.yaml", limits=RUN_PLAN_LIMITS)
    try:
        return Plan.model_validate(data)
    except ValidationError:
        pass
    try:
        validate_model(Plan, load_yaml(run_dir / "procedure.yaml", limits=RUN_PLAN_LIMITS))
    except DiagnosticError as exc:
        raise RunFileError(exc.diagnostics) from None
    raise RunFileError.at(run_dir / "procedure.yaml", "cannot be read as a plan")  # pragma: no cover


@dataclass(frozen=True)
class RunFiles:
    """What :func:`check_resumable` read: the run's meta and plan."""

    meta: RunMeta
    plan: Plan


def check_resumable(run_dir: Path) -> RunFiles:
    """The run's meta and plan; raises DiagnosticError naming every file of ``run_dir`` that resume
    could not use."""
    errors: list[Diagnostic] = []
    meta = plan = None
    try:
        meta = load_meta(run_dir)
    except DiagnosticError as exc:
        errors.extend(exc.diagnostics)
    if not (run_dir / "procedure.yaml").exists() and not (run_dir / "procedure.yaml").is_symlink():
        errors.append(Diagnostic(Mark(str(run_dir / "procedure.yaml"), 1, 1),
                                 "missing: the resolved plan of the run is needed to resume it"))
    else:
        try:
            plan = load_run_plan(run_dir)
        except DiagnosticError as exc:
            errors.extend(exc.diagnostics)
    try:
        load_rig_doc(inside(run_dir, "rig.yaml"))
    except DiagnosticError as exc:
        errors.extend(exc.diagnostics)
    try:
        inventory = load_sensors(inside(run_dir, "sensors.yaml"))
        if meta is not None:
            inventory.get(meta.sensor)
    except DiagnosticError as exc:
        errors.extend(exc.diagnostics)
    except KeyError as exc:
        errors.append(Diagnostic(Mark(str(run_dir / "sensors.yaml"), 1, 1), str(exc.args[0])))
    if errors:
        raise DiagnosticError(errors)
    assert meta is not None and plan is not None
    return RunFiles(meta, plan)


__all__ = ["RunFiles", "check_resumable", "load_run_plan"]
