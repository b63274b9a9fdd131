"""``rig monitor``: state of health of deployed sensors against their certificates, per station and day.

:mod:`rig.monitor.references` reads what a sensor's certificate and StationXML promise,
:mod:`rig.monitor.job` measures one station-day (:mod:`analysis.station_day`) and compares it
(:mod:`rig.monitor.compare`), :mod:`rig.monitor.dispatch` runs the jobs (serially or on Dask) and
:mod:`rig.monitor.output` writes one JSON per station-day (:mod:`rig.monitor.model`) and the trends,
:mod:`rig.monitor.report` the PDF per station.
"""
