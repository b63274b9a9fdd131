"""One process per run directory: an OS file lock on ``run.lock``, held while the process runs the run.

``fcntl.flock`` is released by the kernel when its holder dies (even by ``kill -9``), so a lock
left by a crashed process never blocks ``rig resume``; the file's contents (pid, host, start time)
only name the holder for the refusal message, they are never trusted to decide.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import stat
from datetime import UTC, datetime
from pathlib import Path
from types import TracebackType

from rig.text_file import not_regular, open_regular

LOCK_NAME = "run.lock"


class RunLocked(RuntimeError):
    """Another process holds the run directory."""


class RunLock:
    """Exclusive ownership of a run directory; a context manager (or ``acquire``/``release``)."""

    def __init__(self, run_dir: str | Path, command: str) -> None:
        self.path = Path(run_dir) / LOCK_NAME
        self.command = command
        self._fd: int | None = None

    def acquire(self) -> None:
        """Take the lock or raise :class:`RunLocked` naming its holder; never waits.

        A ``run.lock`` that is not a regular file of the run (a FIFO, a device, a symlink: a copied
        or crafted directory) is refused, not opened for writing: the holder's details are written
        into the lock file, and must not land in a file elsewhere.
        """
        if (why := _not_a_lock_file(self.path)) is not None:
            raise RunLocked(f"{self.path}: {why}, not a lock file: the run directory is damaged")
        # O_RDWR without O_TRUNC: the holder's details must survive our failed attempt
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_NOCTTY, 0o644)
        try:
            if (why := not_regular(os.fstat(fd).st_mode)) is not None:  # swapped in since the look
                raise RunLocked(f"{self.path}: {why}, not a lock file: the run directory is damaged")
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _describe(os.pread(fd, 4096, 0))
            os.close(fd)
            raise RunLocked(f"{self.path.parent}: the run is in use by {holder}; "
                            "wait for it to end (or stop it) before running it again") from None
        except BaseException:
            os.close(fd)
            raise
        info = {"pid": os.getpid(), "host": socket.gethostname(), "command": self.command,
                "started": datetime.now(UTC).isoformat(timespec="seconds")}
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(info) + "\n").encode(), 0)
        self._fd = fd

    def release(self) -> None:
        """Give the lock up (closing the descriptor releases the flock)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> RunLock:
        self.acquire()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.release()


def _not_a_lock_file(path: Path) -> str | None:
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:  # the first process of the run makes it
        return None
    return "a symlink" if stat.S_ISLNK(mode) else not_regular(mode)


def lock_holder(run_dir: str | Path) -> str | None:
    """Who holds the run's lock (as the refusal names it), or None: probed without taking it.

    A shared lock on a read-only descriptor, dropped at once, so the lock file (the holder's name)
    is left as it is. flock locks belong to the open file, so a lock this process holds on another
    descriptor (the run's own engine) counts as held too.
    A ``run.lock`` that is not a regular file (a FIFO, a device) is never opened: nobody holds it.
    """
    try:
        fh = open_regular(Path(run_dir) / LOCK_NAME)  # a FIFO's open would wait for a writer for ever
    except OSError:
        return None
    with fh:  # closing also drops our probe lock
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return _describe(os.pread(fh.fileno(), 4096, 0))
    return None


def _describe(raw: bytes) -> str:
    try:
        info = json.loads(raw.decode("utf-8"))
        return (f"`rig {info.get('command', '?')}` (pid {info['pid']} on {info['host']}, "
                f"started {info['started']})")
    except (ValueError, KeyError, TypeError):
        # the holder is between taking the lock and writing its details
        return "another process (details not yet written)"
