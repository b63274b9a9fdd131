"""The analysis methods: one registry of what each method is (:mod:`rig.methods.registry`).

A method's declaration (:class:`rig.methods.spec.MethodSpec`) says its name, the channels it can be
given, its default segment patterns, its parameter and result models, the function that runs it and
what its results give a certificate. The procedure schema, the engine's ``analyze`` steps, the worker
jobs, ``rig analyze`` and the certificate read the registry; the models and the runner are named by
dotted path and imported where they are used, so that the registry itself stays light (the command
line builds its parser from it without pydantic or numpy).
"""
