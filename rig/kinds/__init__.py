"""Instrument kinds: one module per kind (a role on the rig) owns its config, actions, planner,
executor, expected state, safe state and live panel; one module per driver (:mod:`rig.kinds.drivers`)
its rig-file entry, factory and simulator; :mod:`rig.kinds.registry` lists both."""
