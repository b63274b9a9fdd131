"""The engine's ``analyze`` steps: run an analysis on the run's own data and segments, save the result.

Each method of the registry (rig/methods/registry.py) reads the run directory (SDS archive + journal
segments) through the same functions ``rig analyze`` uses, writes ``results/<name>.json`` and a row
in the run index, and returns a short summary for the journal. The result file is the record: a row
the index refuses is said in the summary (``index``) and written at the end of the run
(:mod:`rig.engine.index_sync`). A method the registry does not know (a plan of an older version) is
recorded as skipped.

The runners of the reference method's analyses are here; the others' in
:mod:`rig.engine.analysis_beyond`.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from rig.calibration_context import CalibrationContext
from rig.config import CHANNELS, GYRO_CHANNELS, RigConfig, SensorInventory, SensorSpec
from rig.engine.channel_pool import map_channels
from rig.engine.errors import EngineError
from rig.engine.index_sync import CATCH_UP, IndexSync, result_row
from rig.engine.method_call import MethodCall, run_method
from rig.engine.services import Certifier
from rig.methods.registry import CERTIFICATE_STEP, METHODS
from rig.names import inside
from rig.procedure.plan import Action, AnalyzeArgs
from rig.run_segments import no_segments, power_on_before, segment_temperature


def tilt(call: MethodCall) -> tuple[BaseModel, str]:
    """The FOG scale factor from the tilt steps (section 2.1)."""
    from analysis.calibration_tilt import analyze_tilt

    channel = call.channel or "HJY"
    # the set-up's angle from the geometry (an explicit angle_rad is the procedure's own, taken as exact)
    res = analyze_tilt([call.run_dir], channel, segments=call.segments, pattern=call.pattern,
                       geometry=call.ctx.geometry_of(call.args.setup or "lever"), angle_rad=call.args.angle_rad,
                       time_base_ppm=call.ctx.time_base_ppm, with_figure=False)
    return res, channel


def step(call: MethodCall) -> tuple[BaseModel, str]:
    """The accelerometer scale factor from the step-table steps (section 2.2)."""
    from analysis.calibration_step import analyze_step

    channel = call.channel or "HNZ"
    ctx = call.ctx
    height = call.args.height or ctx.accelerometer_step
    res = analyze_step([call.run_dir], channel, segments=call.segments, pattern=call.pattern, height_mm=height * 1e3,
                       height_tol_mm=ctx.gauge_tolerance * 1e3, time_base_ppm=ctx.time_base_ppm, with_figure=False)
    return res, channel


def _power_on(run_dir: Path, segments: list, pattern: str) -> float | None:
    from analysis.selection import select_segments

    chosen = select_segments(segments, pattern)
    return power_on_before(run_dir, min(s.start for s in chosen)) if chosen else None


def earth_rotation(call: MethodCall) -> tuple[BaseModel, str]:
    """The FOG scale factors against the earth's rotation (section 2.3)."""
    from analysis.calibration_earth import analyze_earth_rotation

    pattern, ctx = call.pattern, call.ctx
    ds = call.inventory.datasheet
    res = analyze_earth_rotation([call.run_dir], ctx.latitude_deg, segments=call.segments, pattern=pattern,
                                 latitude_tol_deg=ctx.latitude_tol_deg, level_tol_deg=ctx.level_tol_deg,
                                 bias_limits=ds.bias_limits("gyro"), misalignment_tol_rad=ds.gyro_misalignment or 0.0,
                                 power_on=_power_on(call.run_dir, call.segments, pattern), with_figure=False)
    return res, "HJ*"


def gravity(call: MethodCall) -> tuple[BaseModel, str]:
    """The vertical accelerometer's scale factor against local gravity."""
    from analysis.calibration_earth import analyze_gravity

    channel = call.channel or "HNZ"
    pattern, ctx = call.pattern, call.ctx
    ds = call.inventory.datasheet
    res = analyze_gravity([call.run_dir], channel, ctx.gravity, segments=call.segments, pattern=pattern,
                          g_tol=ctx.gravity_uncertainty, level_tol_deg=ctx.level_tol_deg,
                          bias_limits=ds.bias_limits("accelerometer"),
                          misalignment_tol_rad=ds.accelerometer_misalignment or 0.0,
                          power_on=_power_on(call.run_dir, call.segments, pattern), with_figure=False)
    return res, channel


def noise(call: MethodCall) -> tuple[BaseModel, str]:
    """Allan deviation, PSD, ORD or temperature dependence of every connected channel (or the one
    named), in SI units with the inventory's scale factors, each channel a job of the worker pool. A
    method of one recording analyses several recordings (labels) that match each apart unless the step
    says ``pool: true`` (the same rule as ``rig analyze``, :func:`analysis.selection.split_recordings`)."""
    from analysis.selection import select_segments, split_recordings
    from analysis.self_noise import TemperatureSegment
    from rig.engine.channel_jobs import noise_of_channel

    kind, run_dir, segments, sensor = call.spec.name, call.run_dir, call.segments, call.sensor
    # the same default as `rig analyze` (noise/ambient, noise/baseline, noise/*): an empty selection
    # must not mean "all data"
    pattern = call.pattern
    chosen = select_segments(segments, pattern)
    if not chosen:
        raise no_segments([run_dir], [pattern], segments)
    channels = [call.args.channel] if call.args.channel else [c for c in CHANNELS if sensor.is_connected(c)]
    recordings = [
        TemperatureSegment(segment=s, temperature=t, temperature_std=sd)
        for s in chosen
        for t, sd in [segment_temperature(run_dir, s.label, s.start, s.end)]
    ] if kind == "temperature" else []

    groups = split_recordings(segments, pattern, call.spec.one_recording, pool=bool(getattr(call.params, "pool", False)))
    jobs = [(kind, run_dir, c, segs, call.scale_factor(c), recordings, call.inventory.datasheet.measuring_range(c))
            for _, segs in groups for c in channels]
    done = iter(map_channels(noise_of_channel, jobs))
    per_group = {label: {c: next(done) for c in channels} for label, _ in groups}
    if len(groups) == 1:
        return _ChannelResults(results=per_group[groups[0][0]], selection=groups[0][0]), ",".join(channels)
    return _ChannelResults(results={}, recordings=per_group,
                           selection=f"{len(groups)} recordings matching {pattern!r}, each analysed apart "
                                     "(pool: true pools them)"), ",".join(channels)


#: the analyses run channel by channel (on the worker processes of ``channel_pool``)
NOISE_METHODS = tuple(m.name for m in METHODS.values() if m.channel_job)


class _ChannelResults(BaseModel):
    results: dict[str, Any]  # channel → result, of the one recording (or the pooled selection)
    recordings: dict[str, dict[str, Any]] | None = None  # label → channel → result, where analysed apart
    selection: str | None = None  # the recording (label) or the pooled pattern, or what was analysed apart


def make_runner(
    *, rig: RigConfig, inventory: SensorInventory, sensor: SensorSpec, sync: IndexSync, run_id: str,
    certify: Certifier | None = None,
) -> Callable[[Action, Path], dict[str, Any]]:
    """A function the engine calls (in a worker thread) for each ``analyze`` action; ``certify``
    issues the certificate of a ``certificate`` step."""

    def run(action: Action, run_dir: Path) -> dict[str, Any]:
        assert isinstance(action.args, AnalyzeArgs)
        method = action.args.method
        name = action.args.result_name
        out_dir = run_dir / "results"
        out_dir.mkdir(exist_ok=True)
        if method == CERTIFICATE_STEP:
            if certify is None:
                raise EngineError("this run was given no certificate service (rig.sessions starts runs with it)")
            # this process holds the run's lock and run_end comes after this step: the certificate
            # names this run as its own, which the composer accepts at the run's last step
            return certify(run_dir, sync.index.timeout)
        # checked when the plan was made; this is for a plan that was not (an older run's, a hand
        # edit), before the analysis takes its time
        out_file = inside(out_dir, name, "analysis result name", ".json")
        spec = METHODS.get(method)
        if spec is None:
            return {"name": name, "status": "skipped", "reason": f"analysis '{method}' is not available in the engine"}
        # the run's own rig file is the context of record, as for `rig analyze RUN_DIR`
        result, channel = run_method(spec, action.args, run_dir, CalibrationContext.of_run(run_dir), inventory, sensor)
        payload = result.model_dump(mode="json", exclude={"figure"})
        out_file.write_text(json.dumps(payload, indent=2))
        row = result_row(name, payload, sensor=sensor.serial, channel=channel, created=datetime.now(UTC).isoformat())
        refused = sync.attempt(lambda: sync.index.add_result(run_id, row))
        summary: dict[str, Any] = {"name": name, "channels": channel, "file": f"results/{name}.json",
                                   "segments": action.args.segments}
        if payload.get("recordings"):  # several recordings, each analysed apart: the journal says so
            summary["selection"] = payload.get("selection")
        if row.value is not None:
            unit = "counts/(rad/s)" if channel in GYRO_CHANNELS or channel == "HJ*" else "counts/(m/s^2)"
            summary.update(channel=row.channel, scale_factor=row.value, expanded_uncertainty=row.uncertainty,
                           unit=row.unit or unit)
        if refused is not None:
            summary["index"] = f"not in the run index: {refused}; {CATCH_UP}"
        return summary

    return run
