"""What a run does when its disk fails it (full, read-only, I/O errors).

A failed write must never cost the rig its safe state, and must never lose what was already taken:

- the journal and the recorder report the failure here instead of raising into whatever task wrote;
  the engine is told (``on_failure``) and ends the run at its next checkpoint, status ``failed``,
  with the message :func:`describe` makes ("disk full: cannot write ...");
- each run keeps a small **space reserve** in its directory (``.space-reserve``). The first
  "no space left" releases it, so the teardown's journal lines and the recorder's last chunk still
  fit; the reserve is removed when the run ends in any way but a crash;
- what still cannot be written is kept in memory and, when the run closes, **spilled** to a folder
  outside the runs directory (:func:`spill_dir`, by default ``~/.local/state/sixcal/unwritten/<run>``;
  ``SIXCAL_SPILL_DIR`` overrides it); ``rig resume`` appends it to the run before it goes on
  (:func:`restore_spilled`).
"""

from __future__ import annotations

import errno
import logging
import os
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rig.config import RigConfig

log = logging.getLogger(__name__)

#: bytes set aside per run for an orderly end on a full disk: the teardown's journal lines are a few
#: kB, the recorder's last chunk (5 simulated minutes of six channels) some 700 kB
RESERVE_BYTES = 4 * 1024 * 1024
RESERVE_NAME = ".space-reserve"
SPILL_ENV = "SIXCAL_SPILL_DIR"

_KINDS = {
    errno.ENOSPC: "disk full",
    errno.EDQUOT: "disk quota exceeded",
    errno.EROFS: "read-only file system",
    errno.EIO: "disk I/O error",
    errno.EFBIG: "file too large",
}


class StorageFailure(Exception):
    """A write of the run's data could not be done (the message says what and where)."""


def describe(exc: OSError, path: str | Path | None = None) -> str:
    """``disk full: cannot write runs/x/journal.jsonl: No space left on device`` and the like."""
    kind = _KINDS.get(exc.errno or 0, "write error")
    where = path if path is not None else exc.filename
    reason = exc.strerror or str(exc)
    return f"{kind}: cannot write {where}: {reason}" if where else f"{kind}: {reason}"


def free_bytes(path: Path) -> int:
    """Bytes free for this process on the file system of ``path`` (or of its nearest existing parent)."""
    p = Path(path)
    while not p.exists() and p.parent != p:
        p = p.parent
    return shutil.disk_usage(p).free


def format_bytes(n: float) -> str:
    """``12.3 MB`` (decimal units, as ``df -H`` and the rig file's ``min_free_disk``)."""
    for unit, size in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if abs(n) >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


def spill_dir(run_id: str) -> Path:
    """Where a run's unwritable tail goes: outside the runs directory, on the home file system."""
    root = os.environ.get(SPILL_ENV)
    if root:
        return Path(root) / run_id
    state = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(state) / "sixcal" / "unwritten" / run_id


class Storage:
    """One run's dealings with its disk: the reserve, the first failure, and who is told of it."""

    def __init__(self, run_dir: Path, run_id: str | None = None, *, reserve_bytes: int = RESERVE_BYTES) -> None:
        self.run_dir = Path(run_dir)
        self.run_id = run_id or self.run_dir.name
        self.reserve_path = self.run_dir / RESERVE_NAME
        self.reserve_bytes = reserve_bytes
        self.failure: str | None = None
        self._listeners: list[Callable[[str], None]] = []

    @property
    def spill(self) -> Path:
        """This run's spill folder (see :func:`spill_dir`)."""
        return spill_dir(self.run_id)

    def make_reserve(self) -> None:
        """Set the reserve aside (real blocks, not a sparse file); a disk too full for it is no error here."""
        if self.reserve_bytes <= 0 or self.reserve_path.exists():
            return
        try:
            with open(self.reserve_path, "wb") as fh:
                fh.write(b"\0" * self.reserve_bytes)
        except OSError as exc:
            log.warning("no space reserve for the run: %s", exc)
            self.reserve_path.unlink(missing_ok=True)

    def release_reserve(self) -> bool:
        """Give the reserve back to the file system; True if there was one."""
        try:
            self.reserve_path.unlink()
        except FileNotFoundError:
            return False
        except OSError as exc:  # a read-only file system: nothing to gain
            log.warning("cannot release the space reserve: %s", exc)
            return False
        return True

    def on_failure(self, callback: Callable[[str], None]) -> None:
        """Call ``callback(message)`` at the first failure (at once if it has happened already)."""
        self._listeners.append(callback)
        if self.failure is not None:
            callback(self.failure)

    def failed(self, exc: OSError, path: str | Path | None = None) -> bool:
        """A write failed. Records the first failure and tells the listeners; returns True when the
        write is worth repeating at once (the reserve was just released for it)."""
        first = self.failure is None
        if first:
            self.failure = describe(exc, path)
            log.error("%s", self.failure)
        retry = exc.errno in (errno.ENOSPC, errno.EDQUOT) and self.release_reserve()
        if first:
            for callback in list(self._listeners):
                try:
                    callback(self.failure)  # type: ignore[arg-type]
                except Exception:  # noqa: BLE001 - telling one listener must not stop telling the others
                    log.exception("storage failure listener %r failed", callback)
        return retry

    def close(self) -> None:
        """The run is over: the reserve is not needed any more."""
        self.release_reserve()


def restore_spilled(run_dir: Path, run_id: str | None = None) -> dict[str, int] | None:
    """Append what a run could not write (its spill folder) back to the run; None if there was nothing.

    Journal lines go to the end of ``journal.jsonl``; miniSEED records to the end of their day file
    in ``data/`` (they continue it: the recorder rolled its failed chunk back before spilling it). The
    spill folder is removed once everything is back. Returns what was restored (lines, data files).
    """
    src = spill_dir(run_id or run_dir.name)
    if not src.is_dir():
        return None
    lines = files = 0
    journal = src / "journal.jsonl"
    if journal.is_file():
        data = journal.read_bytes()
        with open(run_dir / "journal.jsonl", "ab") as fh:
            fh.write(data)
        lines = data.count(b"\n")
    data_root = src / "data"
    if data_root.is_dir():
        for f in sorted(p for p in data_root.rglob("*") if p.is_file()):
            target = run_dir / "data" / f.relative_to(data_root)
            target.parent.mkdir(parents=True, exist_ok=True)
            with open(target, "ab") as fh:
                fh.write(f.read_bytes())
            files += 1
    shutil.rmtree(src)
    return {"journal_lines": lines, "data_files": files}


class NotEnoughSpace(RuntimeError):
    """The runs directory's file system has less free space than the rig file's ``safety.min_free_disk``."""


def space_problem(runs_dir: Path, rig: RigConfig) -> str | None:
    """Why a run may not start for lack of disk space, or None."""
    need = rig.safety.min_free_disk
    if need <= 0:
        return None
    try:
        free = free_bytes(runs_dir)
    except OSError as exc:
        return f"cannot tell the free space of {runs_dir}: {exc.strerror or exc}"
    if free < need:
        return (f"only {format_bytes(free)} free on the file system of {runs_dir}, below the "
                f"{format_bytes(need)} the rig file asks a run to keep (safety.min_free_disk)")
    return None
