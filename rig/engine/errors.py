"""How a run ends early: the engine's errors, defined beside the instrument kinds that raise them."""

from __future__ import annotations

from rig.kinds.errors import EngineError, RunAborted, RunFailed

__all__ = ["EngineError", "RunAborted", "RunFailed"]
