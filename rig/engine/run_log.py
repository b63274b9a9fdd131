"""The run log: what libraries and drivers log during a run goes to ``run.log`` in the run directory.

pymodbus in particular logs every retry and stray reply (``ERROR: received pdu without a
corresponding request``); on the operator's terminal those lines read like failures of the run, so
while a run is active the root logger writes to the run's own log file instead, and Python's
last-resort handler (which prints to stderr when nobody handles a record) stays silent.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


class _RunLogHandler(logging.FileHandler):
    """A file handler that stays quiet when its disk refuses a line (a full disk is reported by the
    run itself, :mod:`rig.engine.storage`; logging's own report is a traceback on the terminal)."""

    def handleError(self, record: logging.LogRecord) -> None:  # noqa: N802 - logging's name
        self.dropped = getattr(self, "dropped", 0) + 1


@contextmanager
def run_log(path: Path, level: int = logging.INFO) -> Iterator[logging.Handler]:
    """Send every log record of this process to ``path`` while the block runs."""
    handler = _RunLogHandler(path, encoding="utf-8")
    handler.setFormatter(logging.Formatter("%(asctime)s %(name)s %(levelname)s %(message)s"))
    root = logging.getLogger()
    old_level = root.level
    root.addHandler(handler)
    root.setLevel(level)
    try:
        yield handler
    finally:
        root.removeHandler(handler)
        root.setLevel(old_level)
        handler.close()
