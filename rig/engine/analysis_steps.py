"""The engine's ``analyze`` steps: run an analysis on the run's own data and segments, save the result.

Each method reads the run directory (SDS archive + journal segments) through the same functions
``rig analyze`` uses, writes ``results/<name>.json`` and a row in the run index, and returns a short
summary for the journal. Methods whose analysis is not available yet are recorded as skipped.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from analysis.selection import choose_pattern
from rig.calibration_context import CalibrationContext
from rig.config import CHANNELS, GYRO_CHANNELS, RigConfig, SensorInventory, SensorSpec
from rig.engine.analysis_beyond import METHODS as BEYOND_METHODS
from rig.engine.analysis_beyond import make_method as make_beyond_method
from rig.engine.channel_pool import map_channels
from rig.engine.runstore import RunIndex
from rig.names import inside
from rig.procedure.plan import Action, AnalyzeArgs
from rig.run_segments import load_segments, no_segments, segment_temperature


def _tilt(action: Action, run_dir: Path, ctx: CalibrationContext, segments: list) -> tuple[BaseModel, str]:
    from analysis.calibration_tilt import analyze_tilt

    channel = action.args.channel or "HJY"
    # as written: 'tilt/HJY/pos1' selects the whole position
    pattern = choose_pattern(segments, action.args.segments, "tilt", channel)
    angle = action.args.angle_rad
    res = analyze_tilt([run_dir], channel, segments=segments, pattern=pattern, geometry=ctx.tilt,
                       angle_rad=angle, angle_tol_rad=ctx.angle_tolerance(angle),
                       time_base_ppm=ctx.time_base_ppm, with_figure=False)
    return res, channel


def _step(action: Action, run_dir: Path, ctx: CalibrationContext, segments: list) -> tuple[BaseModel, str]:
    from analysis.calibration_step import analyze_step

    channel = action.args.channel or "HNZ"
    height = action.args.height or ctx.accelerometer_step
    pattern = choose_pattern(segments, action.args.segments, "step", channel)
    res = analyze_step([run_dir], channel, segments=segments, pattern=pattern, height_mm=height * 1e3,
                       height_tol_mm=ctx.gauge_tolerance * 1e3, time_base_ppm=ctx.time_base_ppm,
                       with_figure=False)
    return res, channel


def _earth(action: Action, run_dir: Path, ctx: CalibrationContext, segments: list) -> tuple[BaseModel, str]:
    from analysis.calibration_earth import analyze_earth_rotation

    res = analyze_earth_rotation([run_dir], ctx.latitude_deg, segments=segments,
                                 pattern=choose_pattern(segments, action.args.segments, "earth-rotation"),
                                 latitude_tol_deg=ctx.latitude_tol_deg, with_figure=False)
    return res, "HJ*"


def _gravity(action: Action, run_dir: Path, ctx: CalibrationContext, segments: list) -> tuple[BaseModel, str]:
    from analysis.calibration_earth import analyze_gravity

    channel = action.args.channel or "HNZ"
    res = analyze_gravity([run_dir], channel, ctx.gravity, segments=segments,
                          pattern=choose_pattern(segments, action.args.segments, "gravity", channel),
                          g_tol=ctx.gravity_uncertainty,
                          with_figure=False)
    return res, channel


def _noise(kind: str, inventory: SensorInventory, sensor: SensorSpec) -> Callable[..., tuple[BaseModel, str]]:
    """Allan deviation, PSD, ORD or temperature dependence of every connected channel (or the one
    named), in SI units with the inventory's scale factors."""

    def run(action: Action, run_dir: Path, ctx: CalibrationContext, segments: list) -> tuple[BaseModel, str]:
        from analysis.selection import select_segments
        from analysis.self_noise import TemperatureSegment
        from rig.engine.channel_jobs import noise_of_channel

        # the same default as `rig analyze` (noise/*): an empty selection must not mean "all data"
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

        jobs = [(kind, run_dir, c, chosen, inventory.scale_factor(sensor, c), recordings) for c in channels]
        results: dict[str, Any] = dict(zip(channels, map_channels(noise_of_channel, jobs), strict=True))
        return _ChannelResults(results=results), ",".join(channels)

    return run


#: the analyses run channel by channel (on the worker processes of ``channel_pool``)
NOISE_METHODS = ("allan", "psd", "ord", "temperature")


class _ChannelResults(BaseModel):
    results: dict[str, Any]


METHODS: dict[str, Callable[[Action, Path, CalibrationContext, list], tuple[BaseModel, str]]] = {
    "tilt": _tilt,
    "step": _step,
    "earth-rotation": _earth,
    "gravity": _gravity,
}


def _headline(result: BaseModel) -> tuple[float | None, float | None]:
    sf = getattr(result, "scale_factor", None)
    if sf is None and hasattr(result, "total"):
        sf = result.total.scale_factor
    unc = getattr(result, "uncertainty", None)
    expanded = getattr(unc, "expanded", None) if unc is not None else None
    return (float(sf) if sf is not None else None, float(expanded) if isinstance(expanded, int | float) else None)


def make_runner(
    *, rig: RigConfig, inventory: SensorInventory, sensor: SensorSpec, index: RunIndex, run_id: str
) -> Callable[[Action, Path], dict[str, Any]]:
    """A function the engine calls (in a worker thread) for each ``analyze`` action."""

    def run(action: Action, run_dir: Path) -> dict[str, Any]:
        assert isinstance(action.args, AnalyzeArgs)
        method = action.args.method
        name = action.args.result_name
        out_dir = run_dir / "results"
        out_dir.mkdir(exist_ok=True)
        if method == "certificate":
            return _certificate(run_dir)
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
        result, channel = fn(action, run_dir, CalibrationContext.of_run(run_dir), load_segments(run_dir))
        payload = result.model_dump(mode="json", exclude={"figure"})
        out_file.write_text(json.dumps(payload, indent=2))
        value, expanded = _headline(result)
        index.add_result(run_id, name, payload, sensor=sensor.serial, channel=channel, value=value,
                         uncertainty=expanded, unit=getattr(result, "unit", None))
        summary: dict[str, Any] = {"name": name, "channels": channel, "file": f"results/{name}.json",
                                   "segments": action.args.segments}
        if value is not None:
            unit = "counts/(rad/s)" if channel in GYRO_CHANNELS or channel == "HJ*" else "counts/(m/s^2)"
            summary.update(scale_factor=value, expanded_uncertainty=expanded, unit=unit)
        return summary

    return run


def _certificate(run_dir: Path) -> dict[str, Any]:
    """The certificate of this run's sensor from this run's results, written into the run directory."""
    from rig.cli_certificate import issue_certificate

    cert, paths = issue_certificate([run_dir])
    return {"name": "certificate", "number": cert.number, "sensor": cert.item.serial,
            "files": {k: str(p.relative_to(run_dir)) for k, p in paths.items()},
            "verdicts": {v: sum(1 for c in cert.conformity if c.verdict == v) for v in ("pass", "marginal", "fail")}}

