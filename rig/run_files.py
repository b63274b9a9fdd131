"""Checking a run directory before ``rig resume`` (or ``rig show``) uses it: every file it needs, read
and validated.

A run directory is written by Sixcal, but it may be damaged (a disk filling up, a hand edit, a copy
that missed a file). Resume refuses such a directory with the file and place of the problem and
exit 2, before the index row or the journal is touched. The files are read through
:class:`~rig.run_dir.RunDir`, as untrusted input (:mod:`rig.run_input`): inside the run, regular, bounded.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rig.diagnostics import Diagnostic, DiagnosticError, Mark
from rig.procedure.plan import Plan
from rig.run_dir import RunDir
from rig.run_input import RunMeta


@dataclass(frozen=True)
class RunFiles:
    """What :func:`check_resumable` read: the run (its files read once), its meta and plan."""

    run: RunDir
    meta: RunMeta
    plan: Plan


def check_resumable(run_dir: Path | RunDir) -> RunFiles:
    """The run's meta and plan; raises DiagnosticError naming every file of ``run_dir`` that resume
    could not use."""
    run = run_dir if isinstance(run_dir, RunDir) else RunDir(run_dir)
    errors: list[Diagnostic] = []
    meta = plan = None
    try:
        meta = run.meta()
    except DiagnosticError as exc:
        errors.extend(exc.diagnostics)
    if not run.plan_file.exists() and not run.plan_file.is_symlink():
        errors.append(Diagnostic(Mark(str(run.plan_file), 1, 1),
                                 "missing: the resolved plan of the run is needed to resume it"))
    else:
        try:
            plan = run.plan()
        except DiagnosticError as exc:
            errors.extend(exc.diagnostics)
    try:
        run.rig()
    except DiagnosticError as exc:
        errors.extend(exc.diagnostics)
    try:
        inventory = run.sensors()
        if meta is not None:
            inventory.get(meta.sensor)
    except DiagnosticError as exc:
        errors.extend(exc.diagnostics)
    except KeyError as exc:
        errors.append(Diagnostic(Mark(str(run.sensors_file), 1, 1), str(exc.args[0])))
    if errors:
        raise DiagnosticError(errors)
    assert meta is not None and plan is not None
    return RunFiles(run, meta, plan)


__all__ = ["RunFiles", "check_resumable"]
