"""A run's rows in the run index, kept up with its directory.

The run directory is the record (``journal.jsonl``, ``run.json``, ``results/*.json``); the index
(``runs/index.sqlite``) is a cache of it for the listings and the history. A write the index refuses
(another process held its lock past the bounded wait, or the file is damaged) must not fail the
analysis or the run that made it: it is journalled (an ``index`` event, or the ``index`` field of the
analysis' summary) and, at the end of the run, the run's rows are written again from its directory.
``rig runs --repair`` rebuilds every run's rows the same way (:func:`rows_of_run`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from rig.engine.events import Analysis, RunStart
from rig.engine.journal import JournalTail
from rig.engine.observer import EventBus
from rig.engine.run_state import run_state
from rig.engine.runstore import REPAIR_HINT, IndexUnavailable, ResultRow, RunIndex, RunRow
from rig.result_text import shown_results
from rig.run_input import RunFileError, inside, load_meta, load_run_json

#: what the rows are rebuilt from (the other journal lines are not parsed)
_ROW_EVENTS = ("run_start", "analysis")


def result_row(name: str, payload: dict[str, Any], *, sensor: str | None, channel: str | None,
               created: str) -> ResultRow:
    """The index row of one result file: its value and U columns are the one scale factor it shows
    (:func:`rig.result_text.shown_results`: an earth-rotation result's vertical gyro), none where it
    shows several or none."""
    shown = shown_results(payload, channel)
    one = shown[0] if len(shown) == 1 else None
    unit = one.unit if one is not None else payload.get("unit")
    return ResultRow(name=name, sensor=sensor, channel=one.channel if one is not None else channel,
                     value=one.value if one is not None else None,
                     uncertainty=one.expanded if one is not None else None,
                     unit=unit if isinstance(unit, str) else None, created=created, payload=payload)


def rows_of_run(run_dir: Path) -> tuple[RunRow, list[ResultRow]]:
    """A run's index rows from its directory alone: the run from ``run.json`` and the journal (its
    status from :func:`~rig.engine.run_state.run_state`: a run without run_end stays 'running', as a
    process that died leaves it), a result per analysis the journal records with a result file."""
    meta = load_meta(run_dir)
    events, _ = JournalTail(inside(run_dir, "journal.jsonl"), wanted=_ROW_EVENTS).new_events()
    start = next((e for e in events if isinstance(e, RunStart)), None)
    if start is None:
        raise ValueError(f"{run_dir / 'journal.jsonl'}: no run_start line")
    state = run_state(run_dir)
    sensor = meta.sensor or start.sensor
    results: dict[str, ResultRow] = {}
    for ev in events:
        res = (ev.result or {}) if isinstance(ev, Analysis) and ev.status == "ok" else {}
        path = run_dir / str(res.get("file", ""))
        if res.get("file") and res.get("name") and path.is_file():
            # a later analysis of the same name (after a resume) replaces the earlier; only a file of
            # the run's results/ is its result (rig.run_input)
            payload = load_run_json(run_dir, str(res["file"]), folder="results", role="result named in the journal")
            if not isinstance(payload, dict):
                raise RunFileError.at(path, "a result file must hold a JSON object")
            results[str(res["name"])] = result_row(str(res["name"]), payload, sensor=sensor,
                                                   channel=res.get("channels"), created=ev.utc)
    ended = state.state == "ended"
    row = RunRow(id=meta.run_id, procedure=start.procedure, sensor=sensor, rig=start.rig,
                 simulated=start.simulated, started=start.utc, ended=state.ended if ended else None,
                 status=(state.status or "running") if ended else "running",
                 directory=str(run_dir), message=state.message if ended else None)
    return row, list(results.values())


class IndexSync:
    """The index writes of one run's process; what the index refuses is journalled, not raised.

    ``rewrite``: write the run's rows from its directory at the end even if this process had no
    refusal (a resumed run: the process that died may have left the index behind).
    """

    def __init__(self, index: RunIndex, run_id: str, run_dir: Path, *, rewrite: bool = False) -> None:
        self.index = index
        self.run_id = run_id
        self.run_dir = run_dir
        self.rewrite = rewrite
        #: why the index does not have all of the run (its latest refusal), or None
        self.behind: str | None = None

    def attempt(self, write: Callable[[], None]) -> str | None:
        """Do one index write; None, or why the index refused it (the run is then behind)."""
        try:
            write()
        except IndexUnavailable as exc:
            self.behind = str(exc)
            return self.behind
        return None

    @staticmethod
    def report(journal: EventBus, what: str, refused: str | None) -> None:
        """Journal a refused write (``refused``: the reason :meth:`attempt` gave, None: nothing to say)."""
        if refused is not None:
            journal.write("index", write=what, ok=False, message=f"{refused}; {CATCH_UP}")

    def catch_up(self, journal: EventBus, *, status: str, ended: str, message: str) -> None:
        """At the end of the run: write its rows again from its directory, with how it ended, if the
        index refused anything (or ``rewrite``); journal a failure, and a success that made good a
        refusal. Never raises: the run is over, and its directory says all."""
        refused = self.behind
        if refused is None and not self.rewrite:
            return
        try:
            row, results = rows_of_run(self.run_dir)
        except (OSError, ValueError) as exc:  # the disk refused the run's files: rig runs --repair later
            self.behind = f"the run's rows could not be read back from {self.run_dir}: {exc}"
        else:
            row = row.model_copy(update={"status": status, "ended": ended, "message": message})
            if self.attempt(lambda: self.index.replace_run(row, results)) is None:
                self.behind = None
                if refused is not None:
                    journal.write("index", write="catch-up", ok=True, message=(
                        f"the run's row and {len(results)} result(s) written from the run directory"))
                return
        journal.write("index", write="catch-up", ok=False,
                      message=with_repair(self.behind or "the index refused the run's rows"))


CATCH_UP = "written again from the run directory at the end of the run"


def with_repair(reason: str) -> str:
    """``reason`` an index refused a run's rows, with how to get them in later."""
    return reason if REPAIR_HINT in reason else f"{reason}; {REPAIR_HINT}"
