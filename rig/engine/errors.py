"""How a run ends early: an abort (operator, interlock, Ctrl-C) or a step that could not be carried out.

Their own module so that the instrument kinds (rig/kinds/) can raise them without importing the engine.
"""

from __future__ import annotations


class RunAborted(Exception):
    """The run was aborted (operator, interlock, Ctrl-C)."""


class EngineError(Exception):
    """A step could not be carried out."""


class RunFailed(EngineError):
    """The run cannot go on (its disk refused the data): it ends 'failed' with this message."""
