"""Instrument kinds: one module per kind owns its config, actions, planner, executor, driver factory,
simulator role, expected state and safe state; :mod:`rig.kinds.registry` lists them."""
