"""Everything the TUI reads of the runs directory: the run index, and through the run directory's
owner (:class:`~rig.run_dir.RunDir`) a run's status as its directory tells it, its certificates, and
what resuming it needs.

The run directories are input like any other (:mod:`rig.run_input`): nothing here opens a FIFO or a
device (one would block the app's thread for ever), and a malformed file is one line of the run's
detail, never an exception that takes the app down.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ConfigDict

from rig.engine.runstore import IndexUnavailable, RunIndex
from rig.procedure import Plan
from rig.run_dir import RunDir
from rig.run_files import check_resumable
from rig.run_input import RunFileError, load_run_json, validated

T = TypeVar("T")

INDEX_NAME = "index.sqlite"


class RunsView:
    """The run index of one runs directory, read on demand; ``problem`` says why it could not be."""

    def __init__(self, runs_dir: Path) -> None:
        self.runs_dir = runs_dir
        self.problem: str | None = None  # e.g. "runs/index.sqlite is damaged: ... (rig runs --repair ...)"

    @property
    def index_path(self) -> Path:
        """The run index file."""
        return self.runs_dir / INDEX_NAME

    def exists(self) -> bool:
        """Whether there is an index yet."""
        return self.index_path.is_file()

    def _read(self, read: Callable[[RunIndex], T], default: T) -> T:
        if not self.exists():
            return default
        try:
            return read(RunIndex(self.index_path))
        except IndexUnavailable as exc:
            self.problem = str(exc)
            return default

    def runs(self) -> list[dict[str, Any]]:
        """Every run of the index, newest first."""
        self.problem = None
        none: list[dict[str, Any]] = []
        return list(reversed(self._read(lambda idx: idx.runs(), none)))

    def run(self, run_id: str) -> dict[str, Any] | None:
        """One run's row."""
        return self._read(lambda idx: idx.run(run_id), None)

    def results(self, run_id: str) -> list[dict[str, Any]]:
        """One run's result rows."""
        return self._read(lambda idx: idx.results(run_id), [])

    def stamp(self) -> tuple[int, ...]:
        """What changes when a run starts, ends or writes a result, from this process or another one
        (``rig run`` into the same runs directory): the directory's and the index's modification times
        (SQLite writes to its ``-wal`` file first). Cheap enough for a timer: a few ``stat`` calls."""
        out = []
        for p in (self.runs_dir, self.index_path, self.index_path.with_name(INDEX_NAME + "-wal")):
            try:
                st = p.stat()
                out += [st.st_mtime_ns, st.st_size]
            except OSError:
                out += [-1, -1]
        return tuple(out)


def shown_status(row: dict[str, Any], active_id: str | None) -> str:
    """The run's status as its directory tells it (:func:`~rig.engine.run_state.run_status`: the
    index still says 'running' for a run whose process died); the app's own run is running."""
    if row["id"] == active_id:
        return str(row["status"])
    return RunDir(row["directory"]).status(row["status"])[0]


def resumable(run_dir: Path) -> tuple[Plan, bool]:
    """The plan of an interrupted run and whether its rig is simulated (raises DiagnosticError,
    OSError or ValueError saying what stops it)."""
    files = check_resumable(run_dir)
    return files.plan, files.run.rig().simulated


class ConformityVerdict(BaseModel):
    channel: str
    verdict: str


class _Verdicts(BaseModel):
    """What the History shows of a certificate file (the rest of the model is not read)."""

    model_config = ConfigDict(extra="ignore")

    number: str = ""
    conformity: list[ConformityVerdict]


def certificate_lines(run_dir: Path) -> list[str]:
    """Each certificate of the run directory: its number and verdicts, and its PDF; a file that
    cannot be read is one line saying why."""
    out = []
    for p in RunDir(run_dir).certificate_files():
        try:
            cert = validated(_Verdicts, load_run_json(run_dir, p.name, finite=False), p, what="certificate")
        except RunFileError as exc:
            out.append(f"  {str(exc).splitlines()[0]}")
            continue
        out.append(f"  certificate {cert.number}: {', '.join(f'{c.channel} {c.verdict}' for c in cert.conformity)}")
        out.append(f"  {p.with_suffix('.pdf')}")
    return out
