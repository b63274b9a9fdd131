"""The engine's ``analyze`` methods beyond the reference method (the paper's).

- ``accelerometer-tilt``: HNX (from the HJY tilt runs) or HNY (from the HJX runs), from the tilt steps;
- ``tilt-crosscheck``: per tilt step, the gyro angle against asin(Δa/g);
- ``cross-axis``: the gyro and accelerometer sensitivity matrices from all tilt and HNZ step runs;
- ``earth-multiposition``: each gyro's earth-rate scale factor and bias from several orientations;
- ``gravity-multiposition``: each accelerometer's scale factor, bias and misalignment from several faces.

A tilt run is one top-level position segment ``tilt/<gyro>/pos<n>``; a step run ``step/HNZ/pos<n>``;
a multi-position recording is the segments ``.../h<heading>/r<roll>`` or ``.../h<heading>/<face>``.
"""

from __future__ import annotations

import re
from pathlib import Path

from pydantic import BaseModel

from analysis.io import AnalysisInputError, Segment, read_channel
from analysis.selection import select_pieces, select_segments
from analysis.tilt_responses import ACCELS, GYROS, TiltRunResponses, measure_tilt_run
from rig.calibration_context import CalibrationContext
from rig.engine.method_call import MethodCall

_RUN = re.compile(r"^(tilt|step)/(H[JN][XYZ])/pos([12])$")
#: relative standard uncertainty given to inventory scale factors used as the cross-check's references
INVENTORY_REL_U = 1e-3


def _position_segments(segments: list[Segment], pattern: str, kind: str) -> list[tuple[str, int, Segment]]:
    out = []
    for s in select_segments(segments, pattern):
        m = _RUN.match(s.label)
        if m and m[1] == kind:
            out.append((m[2], int(m[3]), s))
    if not out:
        raise AnalysisInputError(f"no {kind} position segment ('{kind}/<channel>/pos<n>') matches {pattern!r}")
    return out


def tilt_runs(run_dir: Path, segments: list[Segment], pattern: str, ctx: CalibrationContext) -> list[TiltRunResponses]:
    """Every tilt position in ``pattern``, measured on all six channels."""
    theta = ctx.tilt.angle()
    data = {ch: read_channel([run_dir], ch) for ch in (*GYROS, *ACCELS)}
    runs = []
    for axis, pos, seg in _position_segments(segments, pattern, "tilt"):
        chans = {ch: select_pieces(p, [seg], seg.label) for ch, p in data.items() if p}
        runs.append(measure_tilt_run(chans, axis, theta, position=pos))
    return runs


def _nominal(call: MethodCall) -> dict[str, float]:
    """The unit's inventory scale factors of its connected channels, as the nominal ones."""
    return {c: call.scale_factor(c) for c in (*GYROS, *ACCELS) if call.sensor.is_connected(c)}


def accelerometer_tilt(call: MethodCall) -> tuple[BaseModel, str]:
    """HNX or HNY from the tilt steps of the perpendicular gyro's runs."""
    from analysis.cross_axis import accelerometer_tilt_scale_factor

    channel = call.channel or "HNX"
    ctx = call.ctx
    runs = tilt_runs(call.run_dir, call.segments, call.pattern, ctx)
    return accelerometer_tilt_scale_factor(runs, channel, ctx.gravity, g_tol=ctx.gravity_uncertainty,
                                           geometry=ctx.tilt), channel


def tilt_crosscheck(call: MethodCall) -> tuple[BaseModel, str]:
    """Per tilt step, the gyro's angle against asin(Δa/g) of the perpendicular accelerometer."""
    from analysis.cross_axis import PERPENDICULAR
    from analysis.tilt_crosscheck import tilt_crosscheck as crosscheck

    axis = call.channel or "HJY"
    if axis not in PERPENDICULAR:
        raise AnalysisInputError(f"tilt-crosscheck: channel must be HJX or HJY, got {axis}")
    ctx = call.ctx
    runs = tilt_runs(call.run_dir, call.segments, call.pattern, ctx)
    acc = PERPENDICULAR[axis][0]
    nominal = _nominal(call)
    res = crosscheck(runs, nominal[axis], nominal[acc], ctx.gravity, gyro_sf_rel_u=INVENTORY_REL_U,
                     accel_sf_rel_u=INVENTORY_REL_U, g_rel_u=ctx.gravity_uncertainty / ctx.gravity / 3**0.5)
    res.notes.append(f"scale factors from the sensor inventory, taken as ±{INVENTORY_REL_U:.1%} (1σ)")
    return res, f"{axis},{acc}"


def cross_axis(call: MethodCall) -> tuple[BaseModel, str]:
    """Both triads' sensitivity matrices from every tilt run (and the HNZ step runs)."""
    from analysis.cross_axis import (
        CrossAxisResult,
        accelerometer_sensitivity_matrix,
        accelerometer_tilt_scale_factor,
        gyro_sensitivity_matrix,
        measure_step_run,
    )

    ctx, segments, nominal = call.ctx, call.segments, _nominal(call)
    runs = tilt_runs(call.run_dir, segments, call.pattern, ctx)
    gyro = gyro_sensitivity_matrix(runs, nominal, mount_tol_rad=ctx.tilt.alignment_tol_rad)
    measured: dict[str, float] = {}
    for ch in ("HNX", "HNY"):
        try:
            measured[ch] = accelerometer_tilt_scale_factor(runs, ch, ctx.gravity, geometry=ctx.tilt).scale_factor
        except AnalysisInputError:
            pass
    steps = []
    try:
        step_segs = _position_segments(segments, "step/HNZ/*", "step")
    except AnalysisInputError:
        step_segs = []
    if step_segs:
        data = {ch: read_channel([call.run_dir], ch) for ch in ACCELS}
        for axis, _pos, seg in step_segs:
            steps.append(measure_step_run({ch: select_pieces(p, [seg], seg.label) for ch, p in data.items() if p}, axis))
    acc = accelerometer_sensitivity_matrix(runs, ctx.gravity, nominal, step_runs=steps, measured=measured,
                                           mount_tol_rad=ctx.tilt.alignment_tol_rad)
    return CrossAxisResult(gyro=gyro, accelerometer=acc), "HJ*,HN*"


def earth_multiposition(call: MethodCall) -> tuple[BaseModel, str]:
    """Each gyro's earth-rate scale factor and bias from several orientations."""
    from analysis.earth_multiposition import earth_multiposition as fit
    from analysis.earth_multiposition import group_positions

    pattern, ctx = call.pattern, call.ctx
    groups = group_positions(call.segments, pattern)
    data = [read_channel([call.run_dir], ch) for ch in GYROS]
    positions = [(o, [select_pieces(p, segs, pattern) for p in data]) for o, segs in groups]
    ds = call.inventory.datasheet
    return fit(positions, ctx.latitude_deg, latitude_tol_deg=ctx.latitude_tol_deg,
               heading_tol_deg=ctx.heading_tol_deg, level_tol_deg=ctx.level_tol_deg,
               misalignment_tol_rad=ds.gyro_misalignment or 1e-3, placement_tol_deg=ctx.placement_tol_deg,
               bias_drift_tol=ds.gyro_bias_drift or 0.0), "HJ*"


def gravity_multiposition(call: MethodCall) -> tuple[BaseModel, str]:
    """Each accelerometer's scale factor, bias and misalignment from several faces."""
    from analysis.earth_multiposition import group_positions
    from analysis.gravity_multiposition import gravity_multiposition as fit

    pattern, ctx = call.pattern, call.ctx
    groups = group_positions(call.segments, pattern)
    data = [read_channel([call.run_dir], ch) for ch in ACCELS]
    positions = [(o, [select_pieces(p, segs, pattern) for p in data]) for o, segs in groups]
    return fit(positions, ctx.gravity, g_tol=ctx.gravity_uncertainty, level_tol_deg=ctx.level_tol_deg,
               bias_drift_tol=call.inventory.datasheet.accelerometer_bias_drift or 0.0), "HN*"
