"""The runs a certificate is made of: read through :class:`~rig.run_dir.RunDir` (as untrusted input),
refused when they have not ended, and what the certificate takes from them directly (the times, the
reference thermometers' readings)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from analysis.io import AnalysisInputError
from rig.certificate.model import Environment
from rig.engine.events import ActionStart, Reading, RunStart
from rig.run_dir import RunAnalysis, RunDir
from rig.run_segments import temperature_instruments

#: an analysis of these segments is the temperature sweep's scale factor against temperature, not the
#: basement calibration (the sweep's section of the certificate reads them)
SWEEP_PREFIX = "temperature/"


class CertificateInputError(AnalysisInputError):
    """A run directory cannot be certified (names the directory)."""


def load_run(path: Path | RunDir) -> RunDir:
    """A run directory a certificate can read: its ``run.json``, plan and journal (each read once)."""
    run = path if isinstance(path, RunDir) else RunDir(path)
    if not run.has_meta():
        raise CertificateInputError(f"{run.path}: not a run directory (no journal.jsonl / run.json)")
    run.meta()
    run.plan()
    run.events()
    return run


def certified_analyses(run: RunDir) -> list[RunAnalysis]:
    """The analyses of the run a certificate is made of: all but the temperature sweep's."""
    return [a for a in run.analyses() if not a.segments.startswith(SWEEP_PREFIX)]


def source(run: RunDir, file: Path) -> str:
    """A result file as the certificate names it: ``<run id>/results/<name>.json``."""
    return f"{run.run_id}/{file.relative_to(run.path)}"


def position_label(run: RunDir, found: RunAnalysis) -> str:
    """The position a result was recorded in, as the certificate shows it (``pos2``: the plan mounted
    the sensor in position 2 for its segments); the result's name where the plan says none."""
    position = run.position_of(found.segments)
    return f"pos{position}" if position is not None else found.file.name.removesuffix(".json")


@dataclass(frozen=True)
class _Completeness:
    status: str  # as the certificate shows it
    missing: str | None = None  # why the run is not complete (None: it is)
    own: bool = False  # the run's own certificate step asks (--provisional is no answer there)


def _completeness(run: RunDir, own_run: Path | None) -> _Completeness:
    """Whether ``run`` is over (:func:`~rig.engine.run_state.run_state`).

    ``own_run`` is the run whose own ``analyze: {method: certificate}`` step makes this certificate:
    it is running (its engine holds the lock) and has no run_end yet, and that is complete enough
    when the certificate is its last step, so that nothing it measures comes after the certificate.
    """
    state = run.state()
    if state.state == "ended":
        return _Completeness(state.status or "ended")
    if state.state == "running" and own_run is not None and run.path.resolve() == own_run.resolve():
        last = run.plan().last_index
        now = max((e.index for e in run.events() if isinstance(e, ActionStart)), default=0)
        if now == last:
            return _Completeness("running its last step (this certificate)")
        return _Completeness("running", f"a run's own certificate step must be its last; this is step {now}, "
                                        f"and the run goes on to step {last}", own=True)
    return _Completeness(state.state, state.why_not_complete())


def refuse_incomplete(runs: list[RunDir], own_run: Path | None, provisional: bool) -> tuple[dict[str, str], str | None]:
    """Each run's status as shown, and the provisional mark (None: every run is complete).

    A run that is still running or was interrupted is refused (naming it) unless ``provisional``:
    a certificate of part of a run would otherwise look like the calibration of record.
    """
    done = {r.run_id: _completeness(r, own_run) for r in runs}
    missing = [r for r in runs if done[r.run_id].missing is not None]
    if missing and not provisional:
        r, why = missing[0], done[missing[0].run_id]
        raise CertificateInputError(f"{r.path}: not certified: {why.missing}" + ("" if why.own else (
            "; certify it when it has ended, or give --provisional for a certificate marked PROVISIONAL on every page")))
    mark = None
    if missing:
        ids = ", ".join(r.run_id for r in missing)
        mark = f"PROVISIONAL — run{'s' if len(missing) > 1 else ''} {ids} not complete"
    return {k: c.status for k, c in done.items()}, mark


def started(run: RunDir) -> float:
    """The clock time of the run's start (0 without one): the order the runs are shown in."""
    return next((e.ts for e in run.events() if isinstance(e, RunStart)), 0.0)


def times(runs: list[RunDir]) -> tuple[str, str]:
    """The start of the first run and the end of the last, as the journals record them (UTC)."""
    starts = [e.utc for r in runs for e in r.events() if isinstance(e, RunStart)]
    ends = [e.utc for r in runs for e in r.events()]
    return min(starts or ends), max(ends)


def environment(runs: list[RunDir]) -> Environment:
    """The temperature at the sensor over the runs, from the reference thermometers each run's own rig
    file names."""
    names = {r.path: temperature_instruments(r, "thermometer") for r in runs}
    shown = ", ".join(dict.fromkeys(n for ns in names.values() for n in ns)) or "reference thermometer"
    # a thermometer's NaN is journalled as read; it is no temperature of the calibration
    vals = [e.value for r in runs for e in r.events()
            if isinstance(e, Reading) and e.instrument in names[r.path] and e.value is not None
            and math.isfinite(e.value)]
    if not vals:
        return Environment(source=f"{shown} (no readings in these runs)", n_readings=0, mean=None, minimum=None,
                           maximum=None)
    return Environment(source=f"{shown} probe at the sensor", n_readings=len(vals), mean=float(np.mean(vals)),
                       minimum=float(min(vals)), maximum=float(max(vals)))
