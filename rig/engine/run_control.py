"""What the run is asked to do from outside the procedure: pause, continue, abort, and a disk that
refused the run's data. The operator (terminal, TUI, signals), the interlocks and the storage ask
here; the control loop takes the request at its next checkpoint (:meth:`RunControl.raise_if_ending`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from rig.engine.errors import RunAborted, RunFailed

if TYPE_CHECKING:
    from rig.engine.engine_state import EngineState
    from rig.engine.journal import Journal


class RunControl:
    """Requests to the run, recorded in its :class:`~rig.engine.engine_state.EngineState`."""

    def __init__(self, state: EngineState, journal: Journal) -> None:
        self.state, self.journal = state, journal

    @property
    def paused(self) -> bool:
        """True while held."""
        return self.state.paused

    def request_pause(self, reason: str = "operator") -> None:
        """Hold the procedure at the next checkpoint (the recorder keeps recording)."""
        s = self.state
        if s.running.is_set():
            s.running.clear()
            s.control.set()
            self.journal.write("pause", reason=reason)

    def request_resume(self) -> None:
        """Continue after a pause."""
        s = self.state
        if not s.running.is_set():
            self.journal.write("continue")
            s.running.set()

    def request_abort(self, reason: str = "operator", *, by: str = "operator") -> None:
        """Stop the run at the next checkpoint and bring the rig to a safe state.

        ``by`` is who asked (``operator``, ``interlock`` or ``storage``): the exit status tells them apart.
        """
        s = self.state
        if s.abort_reason is None:
            s.abort_reason = reason
            s.aborted_by = by
            s.aborted.set()
            s.running.set()
            s.control.set()

    def storage_failed(self, message: str) -> None:
        """The disk refused a write (journal or archive): end the run at the next checkpoint, 'failed'.

        Nothing taken is lost (the journal and the recorder keep it), and the teardown's safe state
        does not depend on the disk."""
        s = self.state
        if s.failure is None:
            s.failure = message
            self.request_abort(message, by="storage")
            s.control.set()  # wakes a waiting step even when an abort was already on its way

    def raise_if_ending(self) -> None:
        """Raise what ends the run, if something asked it to end."""
        s = self.state
        if s.failure is not None:
            raise RunFailed(s.failure)
        if s.abort_reason is not None:
            raise RunAborted(s.abort_reason)
