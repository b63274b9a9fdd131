"""The one vocabulary of a run's status (``rig runs``, ``rig show``, the run summary, the TUI), in a
module without imports, so that the command line's parser can offer it (``rig runs --status``)."""

#: how a run ended (``invalid``: its directory cannot say, or it names an end no engine writes)
ENDED = ("completed", "failed", "aborted", "interrupted", "unsafe", "invalid")
#: ... or that it has not
STATUSES = ("running", *ENDED)
