"""The drivers of the instrument kinds: one module per model of instrument, each exporting ``DRIVER``
(its rig-file entry, factory and simulator); :mod:`rig.kinds.registry` lists them."""
