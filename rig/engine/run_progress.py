"""Where a run is, as the engine reports it to progress displays (:class:`Progress`).

Its own module so that the observer interface and the journal, which the engine uses, can name it
without importing the engine.
"""

from __future__ import annotations

from dataclasses import dataclass

from rig.procedure.plan import Action


@dataclass
class Progress:
    """Where the run is, for progress displays."""

    index: int
    total: int
    action: Action
    elapsed: float  # clock seconds since the run (or resume) started
    eta: float  # expected clock seconds of machine time left (operator time is not counted)
    status: str  # running, paused
    note: str = ""
    planned: float = 0.0  # expected machine seconds of the whole plan (steps done before a resume included)
    operator: float = 0.0  # clock seconds spent waiting for the operator (prompts, pauses) in this process

    @property
    def fraction(self) -> float:
        """Fraction of the plan's machine time done: operator waits move it not at all, a resume continues it."""
        if self.planned > 0:
            return min(1.0, max(0.0, (self.planned - self.eta) / self.planned))
        return self.index / self.total if self.total else 1.0
