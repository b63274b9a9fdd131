"""How a run ends early: an abort (operator, interlock, Ctrl-C) or a step that could not be carried out.

The instrument kinds raise them from their executors and the engine catches them, so they live in
the kinds' layer, below the engine (which re-exports them as :mod:`rig.engine.errors`).
"""

from __future__ import annotations


class RunAborted(Exception):
    """The run was aborted (operator, interlock, Ctrl-C)."""


class EngineError(Exception):
    """A step could not be carried out."""


class RunFailed(EngineError):
    """The run cannot go on (its disk refused the data): it ends 'failed' with this message."""
