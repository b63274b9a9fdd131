"""The engine's ``analyze`` steps: run an analysis on the run's own data and segments, save the result.

Each method reads the run directory (SDS archive + journal segments) through the same functions
``rig analyze`` uses, writes ``results/<name>.json`` and a row in the run index, and returns a short
summary for the journal. The result file is the record: a row the index refuses is said in the
summary (``index``) and written at the end of the run (:mod:`rig.engine.index_sync`). Methods whose
analysis is not available yet are recorded as skipped.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from analysis.selection import choose_pattern
from rig.calibration_context import CalibrationContext
from rig.config import CHANNELS, GYRO_CHANNELS, RigConfig, SensorInventory, SensorSpec
from rig.engine.analysis_beyond import METHODS as BEYOND_METHODS
from rig.engine.analysis_beyond import make_method as make_beyond_method
from rig.engine.channel_pool import map_channels
from rig.engine.errors import EngineError
from rig.engine.index_sync import CATCH_UP, IndexSync, result_row
from rig.engine.services import Certifier
from rig.names import inside
from rig.procedure.plan import Action, AnalyzeArgs
from rig.run_segments import load_segments, no_segments, power_on_before, segment_temperature


def _tilt(action: Action, run_dir: Path, ctx: CalibrationContext, segments: list,
          inventory: SensorInventory) -> tuple[BaseModel, str]:
    from analysis.calibration_tilt import analyze_tilt

    channel = action.args.channel or "HJY"
    # as written: 'tilt/HJY/pos1' selects the whole position
    pattern = choose_pattern(segments, action.args.segments, "tilt", channel)
    # the set-up's angle from the geometry (an explicit angle_rad is the procedure's own, taken as exact)
    res = analyze_tilt([run_dir], channel, segments=segments, pattern=pattern,
                       geometry=ctx.geometry_of(action.args.setup or "lever"), angle_rad=action.args.angle_rad,
                       time_base_ppm=ctx.time_base_ppm, with_figure=False)
    return res, channel


def _step(action: Action, run_dir: Path, ctx: CalibrationContext, segments: list,
          inventory: SensorInventory) -> tuple[BaseModel, str]:
    from analysis.calibration_step import analyze_step

    channel = action.args.channel or "HNZ"
    height = action.args.height or ctx.accelerometer_step
    pattern = choose_pattern(segments, action.args.segments, "step", channel)
    res = analyze_step([run_dir], channel, segments=segments, pattern=pattern, height_mm=height * 1e3,
                       height_tol_mm=ctx.gauge_tolerance * 1e3, time_base_ppm=ctx.time_base_ppm,
                       with_figure=False)
    return res, channel


def _power_on(run_dir: Path, segments: list, pattern: str) -> float | None:
    from analysis.selection import select_segments

    chosen = select_segments(segments, pattern)
    return power_on_before(run_dir, min(s.start for s in chosen)) if chosen else None


def _earth(action: Action, run_dir: Path, ctx: CalibrationContext, segments: list,
           inventory: SensorInventory) -> tuple[BaseModel, str]:
    from analysis.calibration_earth import analyze_earth_rotation

    pattern = choose_pattern(segments, action.args.segments, "earth-rotation")
    ds = inventory.datasheet
    res = analyze_earth_rotation([run_dir], ctx.latitude_deg, segments=segments, pattern=pattern,
                                 latitude_tol_deg=ctx.latitude_tol_deg, level_tol_deg=ctx.level_tol_deg,
                                 bias_limits=ds.bias_limits("gyro"), misalignment_tol_rad=ds.gyro_misalignment or 0.0,
                                 power_on=_power_on(run_dir, segments, pattern), with_figure=False)
    return res, "HJ*"


def _gravity(action: Action, run_dir: Path, ctx: CalibrationContext, segments: list,
             inventory: SensorInventory) -> tuple[BaseModel, str]:
    from analysis.calibration_earth import analyze_gravity

    channel = action.args.channel or "HNZ"
    pattern = choose_pattern(segments, action.args.segments, "gravity", channel)
    ds = inventory.datasheet
    res = analyze_gravity([run_dir], channel, ctx.gravity, segments=segments, pattern=pattern,
                          g_tol=ctx.gravity_uncertainty, level_tol_deg=ctx.level_tol_deg,
                          bias_limits=ds.bias_limits("accelerometer"),
                          misalignment_tol_rad=ds.accelerometer_misalignment or 0.0,
                          power_on=_power_on(run_dir, segments, pattern), with_figure=False)
    return res, channel


def _noise(kind: str, inventory: SensorInventory, sensor: SensorSpec) -> Callable[..., tuple[BaseModel, str]]:
    """Allan deviation, PSD, ORD or temperature dependence of every connected channel (or the one
    named), in SI units with the inventory's scale factors. Allan, PSD and ORD analyse one recording:
    several recordings (labels) that match are analysed each apart unless the step says ``pool: true``
    (the same rule as ``rig analyze``, :func:`analysis.selection.split_recordings`)."""

    def run(action: Action, run_dir: Path, ctx: CalibrationContext, segments: list,
            inventory: SensorInventory = inventory) -> tuple[BaseModel, str]:
        from analysis.selection import select_segments, split_recordings
        from analysis.self_noise import TemperatureSegment
        from rig.engine.channel_jobs import noise_of_channel

        # the same default as `rig analyze` (noise/ambient, noise/baseline, noise/*): an empty selection
        # must not mean "all data"
        pattern = choose_pattern(segments, action.args.segments, kind, action.args.channel)
        chosen = select_segments(segments, pattern)
        if not chosen:
            raise no_segments([run_dir], [pattern], segments)
        channels = [action.args.channel] if action.args.channel else [
            c for c in CHANNELS if sensor.is_connected(c)]
        recordings = [
            TemperatureSegment(segment=s, temperature=t, temperature_std=sd)
            for s in chosen
            for t, sd in [segment_temperature(run_dir, s.label, s.start, s.end)]
        ] if kind == "temperature" else []

        groups = split_recordings(segments, pattern, kind, pool=bool(action.args.pool))
        jobs = [(kind, run_dir, c, segs, inventory.scale_factor(sensor, c), recordings,
                 inventory.datasheet.measuring_range(c)) for _, segs in groups for c in channels]
        done = iter(map_channels(noise_of_channel, jobs))
        per_group = {label: {c: next(done) for c in channels} for label, _ in groups}
        if len(groups) == 1:
            return _ChannelResults(results=per_group[groups[0][0]], selection=groups[0][0]), ",".join(channels)
        return _ChannelResults(results={}, recordings=per_group,
                               selection=f"{len(groups)} recordings matching {pattern!r}, each analysed apart "
                                         "(pool: true pools them)"), ",".join(channels)

    return run

#: the analyses run channel by channel (on the worker processes of ``channel_pool``)
NOISE_METHODS = ("allan", "psd", "ord", "temperature")


class _ChannelResults(BaseModel):
    results: dict[str, Any]  # channel → result, of the one recording (or the pooled selection)
    recordings: dict[str, dict[str, Any]] | None = None  # label → channel → result, where analysed apart
    selection: str | None = None  # the recording (label) or the pooled pattern, or what was analysed apart


METHODS: dict[str, Callable[[Action, Path, CalibrationContext, list, SensorInventory], tuple[BaseModel, str]]] = {
    "tilt": _tilt,
    "step": _step,
    "earth-rotation": _earth,
    "gravity": _gravity,
}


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
        if method == "certificate":
            if certify is None:
                raise EngineError("this run was given no certificate service (rig.sessions starts runs with it)")
            # this process holds the run's lock and run_end comes after this step: the certificate
            # names this run as its own, which the composer accepts at the run's last step
            return certify(run_dir, sync.index.timeout)
        # checked when the plan was made; this is for a plan that was not (an older run's, a hand
        # edit), before the analysis takes its time
        out_file = inside(out_dir, name, "analysis result name", ".json")
        fn = METHODS.get(method)
        if method in NOISE_METHODS:
            fn = _noise(method, inventory, sensor)
        if method in BEYOND_METHODS:
            fn = make_beyond_method(method, inventory, sensor)
        if fn is None:
            return {"name": name, "status": "skipped", "reason": f"analysis '{method}' is not available in the engine yet"}
        # the run's own rig file is the context of record, as for `rig analyze RUN_DIR`
        result, channel = fn(action, run_dir, CalibrationContext.of_run(run_dir), load_segments(run_dir), inventory)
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

