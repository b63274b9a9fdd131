"""The certificate's scale factor against temperature: the temperature sweep's tilt results (segments
``temperature/<channel>/...``, which the basement calibration leaves out) at the reference thermometer's
mean temperature of each, and the temperature coefficient fitted through them
(:mod:`analysis.scale_tempco`)."""

from __future__ import annotations

import math

from analysis.results import StepCalibrationResult
from analysis.scale_tempco import ScaleTempco, TempcoPoint, scale_tempco
from rig.certificate.runs import SWEEP_PREFIX
from rig.run_dir import RunDir
from rig.run_input import validated
from rig.run_segments import load_segments, segment_temperature


def sweep_tempcos(runs: list[RunDir]) -> list[ScaleTempco]:
    """Each channel's temperature coefficient from the runs' sweep results (three temperatures or more)."""
    points: dict[str, list[TempcoPoint]] = {}
    units: dict[str, str] = {}
    common: dict[str, float] = {}
    for run in runs:
        segments = None
        for found in run.analyses():
            if found.method != "tilt" or not found.segments.startswith(SWEEP_PREFIX):
                continue
            label, path = found.segments, found.file
            r = validated(StepCalibrationResult, run.result(path), path)
            if segments is None:
                segments = {s.label: s for s in load_segments(run)}
            seg = segments.get(label)
            if seg is None:
                continue
            temp, _ = segment_temperature(run, label, seg.start, seg.end)
            u_a = math.sqrt(sum(c.contribution**2 for c in r.uncertainty.components if c.type == "A"))
            points.setdefault(r.channel, []).append(TempcoPoint(temperature=temp, scale_factor=r.scale_factor,
                                                                u_type_a=u_a, source=f"{run.run_id}/{path.name}"))
            units[r.channel] = r.unit
            common[r.channel] = max(common.get(r.channel, 0.0), math.sqrt(sum(
                c.relative**2 for c in r.uncertainty.components if c.type == "B")))
    return [scale_tempco(ch, units[ch], sorted(p, key=lambda q: q.temperature), common[ch])
            for ch, p in sorted(points.items()) if len({round(q.temperature, 1) for q in p}) >= 3]
