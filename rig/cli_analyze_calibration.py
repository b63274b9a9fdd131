"""``rig analyze`` subcommands for calibration analysis: tilt, step, earth-rotation, gravity.

Each takes miniSEED files, folders and/or run directories. For a run directory the journal's segments
select the data (``--segment PATTERN``, default per method, e.g. ``tilt/HJY/*``); when the default
pattern matches nothing, the run is refused (exit 2) with the segment labels it has. With ``--json`` exactly one JSON
object goes to stdout; every other message goes to stderr. Bad input exits with status 2 and a message
naming the file or channel.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from rig.cli_analyze_common import add_inputs, note, print_json
from rig.cli_guard import guarded
from rig.cli_types import accelerometer_channel, gyro_channel
from rig.methods.registry import METHODS

if TYPE_CHECKING:
    from pydantic import BaseModel

    from analysis.calibration_earth import BiasLimits
    from analysis.results import SectionScaleFactor, StepCalibrationResult
    from analysis.uncertainty import UncertaintyBudget
    from rig.calibration_context import CalibrationContext
    from rig.config import DataSheet

# the analyses (numpy, scipy, ObsPy) are imported by the handlers that run them, so that building the
# parser, and every other command, starts without them

DEG_H = math.pi / 180.0 / 3600.0  # 1 deg/h in rad/s


def _emit(args: argparse.Namespace, result: BaseModel, human: Callable[[], str]) -> int:
    if args.json:
        exclude = None if args.with_arrays else {"figure"}
        obj = json.loads(result.model_dump_json(exclude=exclude))
        obj["sources"] = [str(f) for f in args.files]
        print_json(obj)
    else:
        print(human())
    return 0


def _budget_lines(b: UncertaintyBudget) -> list[str]:
    out = [f"  uncertainty budget ({b.unit}):"]
    for c in b.components:
        out.append(f"    {c.name:<48} u = {c.contribution:10.4g}  ({c.relative:.2e} rel, {c.distribution})")
    nu = "∞" if b.dof_eff is None else f"{b.dof_eff:.0f}"
    out.append(f"    combined u_c = {b.combined:.4g} (ν_eff = {nu}), U = {b.expanded:.4g} (k = {b.k:g})")
    return out


def _steps_summary(r: StepCalibrationResult, input_text: str) -> str:
    b = r.uncertainty
    std = "n/a" if r.std is None else f"{r.std:.4g} ({r.std / r.scale_factor:.2%})"
    lines = [
        f"{r.method} {r.channel}: {r.n_steps} steps used, {r.n_rejected} rejected; {input_text}",
        f"  scale factor = {b.result} {r.unit} (k = {b.k:g})",
        f"  std of the steps = {std}; mean |height| = {r.mean_abs_height:.6g} {r.height_unit}",
        *_budget_lines(b),
    ]
    for s in r.steps:
        if not s.accepted:
            lines.append(f"  rejected movement at {s.time_iso}: {s.reason}")
    lines += [f"  note: {n}" for n in r.notes]
    return "\n".join(lines)


def _given(value: float | None, default: float) -> float:
    return default if value is None else value


def _context(args: argparse.Namespace) -> CalibrationContext:
    """The calibration context of record: ``--rig FILE``, else the first run directory's own rig file,
    else the lab's default rig file. Options given on the command line override it."""
    from rig.calibration_context import CalibrationContext

    if args.rig is not None:
        return CalibrationContext.from_file(args.rig)
    ctx = CalibrationContext.for_sources(list(args.files))
    note(f"calibration context from {ctx.source}")
    return ctx


# ------------------------------------------------------------------------------------------------ tilt
def _run_tilt(args: argparse.Namespace) -> int:
    from analysis.calibration_tilt import analyze_tilt
    from analysis.io import AnalysisInputError
    from analysis.motion import DetectionOptions
    from rig.cli_analyze_common import select_run_segments

    geo_given = any(v is not None for v in (args.lever, args.height_mm, args.length_mm))
    if args.angle is not None and geo_given:
        raise AnalysisInputError("give either --angle or --lever/--height-mm/--length-mm, not both")
    sel = select_run_segments(args.files, args.segment, METHODS["tilt"].default_patterns(args.channel))
    ctx = _context(args)
    geometry = None
    if args.angle is None:
        base = ctx.geometry_of(args.setup)
        geometry = base.model_copy(update={
            "lever": _given(args.lever, base.lever), "height_mm": _given(args.height_mm, base.height_mm),
            "length_mm": _given(args.length_mm, base.length_mm), "lever_tol": _given(args.lever_tol, base.lever_tol),
            "height_tol_mm": _given(args.height_tol_mm, base.height_tol_mm),
            "length_tol_mm": _given(args.length_tol_mm, base.length_tol_mm),
        })
    opts = DetectionOptions(guard_s=args.guard_s, flat_mode=args.flat_mode, threshold_sigma=args.threshold_sigma,
                            min_separation_s=args.min_separation_s)
    r = analyze_tilt(args.files, args.channel, segments=sel.segments, pattern=sel.pattern, geometry=geometry,
                     angle_rad=args.angle, angle_tol_rad=_given(args.angle_tol, 0.0), options=opts,
                     bias_order=args.bias_order, time_base_ppm=_given(args.time_base_ppm, ctx.time_base_ppm),
                     with_figure=args.with_arrays)
    return _emit(args, r, lambda: _steps_summary(r, f"θ = {r.input_value:.6g} rad"))


# ------------------------------------------------------------------------------------------------ step
def _run_step(args: argparse.Namespace) -> int:
    from analysis.calibration_step import StepTableOptions, analyze_step
    from rig.cli_analyze_common import select_run_segments

    sel = select_run_segments(args.files, args.segment, METHODS["step"].default_patterns(args.channel))
    ctx = _context(args)
    height_mm = _given(args.height_mm, ctx.accelerometer_step * 1e3)
    opts = StepTableOptions(guard_s=args.guard_s, window_s=args.window_s, trend_order=args.trend_order,
                            threshold_sigma=args.threshold_sigma, min_separation_s=args.min_separation_s)
    r = analyze_step(args.files, args.channel, segments=sel.segments, pattern=sel.pattern,
                     height_mm=height_mm, height_tol_mm=_given(args.height_tol_mm, ctx.gauge_tolerance * 1e3),
                     options=opts, time_base_ppm=_given(args.time_base_ppm, ctx.time_base_ppm),
                     with_figure=args.with_arrays)
    return _emit(args, r, lambda: _steps_summary(r, f"displacement = {height_mm:g} mm"))


# ------------------------------------------------------------------------------------------------ earth
def _datasheet(args: argparse.Namespace) -> DataSheet:
    """The data sheet of the sensor model: ``--sensors FILE``, else the first run directory's own
    inventory, else the lab's (config/sensors.yaml)."""
    from rig.config import DEFAULT_SENSORS, load_sensors

    if args.sensors is None:
        own = next((Path(f) / "sensors.yaml" for f in args.files if (Path(f) / "sensors.yaml").is_file()), None)
        args.sensors = own or DEFAULT_SENSORS
    return load_sensors(args.sensors).datasheet


def _bias(args: argparse.Namespace, triad: str, override: float | None) -> BiasLimits | None:
    """The bias limits of a one-orientation result: the data sheet's, the command line's where it gives
    one (0: none known, so the result is indicative)."""
    from analysis.calibration_earth import BiasLimits

    limits = _datasheet(args).bias_limits(triad)  # type: ignore[arg-type]
    if override is None:
        return limits
    if override <= 0:
        return None
    return BiasLimits(bias=override, drift=limits.drift if limits else 0.0, source="command line")


def _since(args: argparse.Namespace, pattern: str) -> float | None:
    """When the run last (re)started before the selected data: the power-on the drift line counts from."""
    from analysis.selection import select_segments
    from rig.run_segments import is_run_dir, load_segments, power_on_before

    for f in args.files:
        if is_run_dir(f):
            segs = select_segments(load_segments(f), pattern)
            if segs:
                return power_on_before(f, min(s.start for s in segs))
    return None


def _section_line(name: str, v: SectionScaleFactor, unit: str) -> str:
    std = "n/a" if v.std is None else f"{v.std:.4g}"
    if v.uncertainty is None:
        return f"  {name:<10} scale factor = {v.scale_factor:.0f} {unit} ({v.indicative}: no U), std {std}"
    return f"  {name:<10} scale factor = {v.uncertainty.result} {unit} (k = {v.uncertainty.k:.3g}), std {std}"


def _run_earth(args: argparse.Namespace) -> int:
    from analysis.calibration_earth import analyze_earth_rotation
    from analysis.io import AnalysisInputError
    from rig.cli_analyze_common import select_run_segments

    chans = tuple(c.strip() for c in args.channels.split(","))
    if len(chans) != 3 or not all(chans):
        raise AnalysisInputError(f"--channels needs three names (horizontal, horizontal, vertical), got {args.channels!r}")
    sel = select_run_segments(args.files, args.segment, METHODS["earth-rotation"].default_patterns())
    ctx = _context(args)
    ds = _datasheet(args)
    pattern = sel.pattern or "*"  # no run directory: no segments to choose from
    r = analyze_earth_rotation(
        args.files, _given(args.latitude, ctx.latitude_deg), channels=(chans[0], chans[1], chans[2]),
        segments=sel.segments, pattern=pattern, section_s=args.section_s, points=args.points,
        latitude_tol_deg=_given(args.latitude_tol_deg, ctx.latitude_tol_deg),
        level_tol_deg=_given(args.level_tol_deg, ctx.level_tol_deg),
        bias_limits=_bias(args, "gyro", None if args.bias_tol_deg_h is None else args.bias_tol_deg_h * DEG_H),
        misalignment_tol_rad=ds.gyro_misalignment or 0.0, power_on=_since(args, pattern), with_figure=args.with_arrays,
    )

    def human() -> str:
        lines = [f"earth rotation, latitude {r.latitude_deg:g}°: {r.n_sections} sections of "
                 f"{r.section_points} points ({r.section_s:g} s)"]
        lines += [_section_line(name, getattr(r, name), r.unit) for name in ("vertical", "horizontal", "total")]
        if r.vertical.uncertainty is not None:
            lines += _budget_lines(r.vertical.uncertainty)
        lines += [f"  note: {n}" for n in r.notes]
        return "\n".join(lines)

    return _emit(args, r, human)


# ------------------------------------------------------------------------------------------------ gravity
def _run_gravity(args: argparse.Namespace) -> int:
    from analysis.calibration_earth import analyze_gravity
    from rig.cli_analyze_common import select_run_segments

    sel = select_run_segments(args.files, args.segment, METHODS["gravity"].default_patterns(args.channel))
    ctx = _context(args)
    ds = _datasheet(args)
    pattern = sel.pattern or "*"  # no run directory: no segments to choose from
    r = analyze_gravity(args.files, args.channel, _given(args.g, ctx.gravity), segments=sel.segments,
                        pattern=pattern, section_s=args.section_s, points=args.points,
                        g_tol=_given(args.g_tol, ctx.gravity_uncertainty),
                        level_tol_deg=_given(args.level_tol_deg, ctx.level_tol_deg),
                        bias_limits=_bias(args, "accelerometer", args.bias_tol),
                        misalignment_tol_rad=ds.accelerometer_misalignment or 0.0, power_on=_since(args, pattern),
                        with_figure=args.with_arrays)

    def human() -> str:
        std = "n/a" if r.std is None else f"{r.std:.4g}"
        head = f"gravity {r.channel}, g = {r.g:g} m/s²: {r.n_sections} sections of {r.section_points} points"
        if r.uncertainty is None:
            lines = [head, f"  scale factor = {r.scale_factor:.0f} {r.unit} ({r.indicative}: no U), std {std}"]
        else:
            lines = [head, f"  scale factor = {r.uncertainty.result} {r.unit} (k = {r.uncertainty.k:.3g}), std {std}",
                     *_budget_lines(r.uncertainty)]
        lines += [f"  note: {n}" for n in r.notes]
        return "\n".join(lines)

    return _emit(args, r, human)


# ------------------------------------------------------------------------------------------------ parsers
def _common(p: argparse.ArgumentParser) -> None:
    add_inputs(p)
    p.add_argument("--with-arrays", action="store_true", help="include the figure arrays in the JSON")
    p.add_argument("--rig", type=Path, default=None,
                   help="rig file giving site, geometry and references (default: the run's own rig.yaml, "
                        "else config/rig.yaml)")


def _detection(p: argparse.ArgumentParser, threshold: float) -> None:
    p.add_argument("--time-base-ppm", type=float, default=None,
                   help="time-base tolerance in ppm (default: the rig file's time_base reference)")
    p.add_argument("--guard-s", type=float, default=0.5, help="guard around each movement (default 0.5 s)")
    p.add_argument("--threshold-sigma", type=float, default=threshold,
                   help=f"movement threshold in robust σ of the noise (default {threshold:g})")
    p.add_argument("--min-separation-s", type=float, default=0.5,
                   help="movements closer than this merge into one (default 0.5 s)")


def _one_orientation(p: argparse.ArgumentParser, bias_flag: str, bias_what: str) -> None:
    """The options of a quiet recording in one orientation: sections, levelling and the bias limits."""
    p.add_argument("--section-s", type=float, default=60.0, help="section length (default 60 s: 6001 points at 100 Hz)")
    p.add_argument("--points", type=int, help="section length in points (overrides --section-s)")
    p.add_argument("--level-tol-deg", type=float, default=None, help="levelling tolerance (default: rig file)")
    p.add_argument("--sensors", type=Path, default=None,
                   help="sensor inventory whose data sheet bounds the bias (default: the run's own, else "
                        "config/sensors.yaml)")
    p.add_argument(bias_flag, type=float, default=None,
                   help=f"{bias_what} (default: the data sheet's; 0: none known, the result is indicative)")


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's subcommands to ``rig analyze``."""
    p = sub.add_parser("tilt", help=METHODS["tilt"].help)
    _common(p)
    _detection(p, 8.0)
    p.add_argument("--channel", default="HJY", type=gyro_channel, help="gyro channel (default HJY)")
    p.add_argument("--setup", choices=["lever", "direct"], default="lever",
                   help="lever: bridge on the rolling lever (default); direct: bridge on the table (the "
                        "temperature set-up), each with the rig file's geometry")
    p.add_argument("--angle", type=float, help="input angle per step in rad (instead of the geometry)")
    p.add_argument("--angle-tol", type=float, default=None, help="tolerance of --angle, rad (rectangular; default 0)")
    p.add_argument("--lever", type=float, help="lever factor a (default: rig file)")
    p.add_argument("--height-mm", type=float, help="table step h in mm (default: rig file)")
    p.add_argument("--length-mm", type=float, help="bridge length L in mm (default: rig file)")
    p.add_argument("--lever-tol", type=float, default=None, help="tolerance of a (default: rig file)")
    p.add_argument("--height-tol-mm", type=float, default=None, help="gauge tolerance (default: rig file)")
    p.add_argument("--length-tol-mm", type=float, default=None, help="bridge length tolerance (default: rig file)")
    p.add_argument("--flat-mode", choices=["half", "full"], default="half",
                   help="half: steps share no flat samples (default); full: the paper's whole flats")
    p.add_argument("--bias-order", type=int, default=1, help="polynomial order of the removed bias (default 1)")
    p.set_defaults(func=guarded("tilt", _run_tilt))

    p = sub.add_parser("step", help=METHODS["step"].help)
    _common(p)
    _detection(p, 12.0)
    p.add_argument("--channel", default="HNZ", type=accelerometer_channel,
                   help="accelerometer channel (default HNZ)")
    p.add_argument("--height-mm", type=float, default=None, help="table displacement (default: rig file)")
    p.add_argument("--height-tol-mm", type=float, default=None, help="its tolerance (default: rig file gauge)")
    p.add_argument("--window-s", type=float, default=0.5, help="quiet window each side of a step (default 0.5 s)")
    p.add_argument("--trend-order", type=int, default=1, help="velocity trend removed per step (default 1)")
    p.set_defaults(func=guarded("step", _run_step))

    p = sub.add_parser("earth-rotation", help=METHODS["earth-rotation"].help)
    _common(p)
    p.add_argument("--latitude", type=float, default=None, help="site latitude in degrees (default: rig file)")
    p.add_argument("--channels", default="HJX,HJY,HJZ", help="horizontal,horizontal,vertical (default HJX,HJY,HJZ)")
    p.add_argument("--latitude-tol-deg", type=float, default=None, help="latitude tolerance (default: rig file)")
    _one_orientation(p, "--bias-tol-deg-h", "gyro turn-on bias limit in deg/h")
    p.set_defaults(func=guarded("earth-rotation", _run_earth))

    p = sub.add_parser("gravity", help=METHODS["gravity"].help)
    _common(p)
    p.add_argument("--channel", default="HNZ", type=accelerometer_channel,
                   help="vertical accelerometer channel (default HNZ)")
    p.add_argument("--g", type=float, default=None, help="local gravity in m/s² (default: the rig file's site)")
    p.add_argument("--g-tol", type=float, default=None,
                   help="tolerance of g in m/s² (default: the rig file's gravity_uncertainty)")
    _one_orientation(p, "--bias-tol", "accelerometer turn-on bias limit in m/s²")
    p.set_defaults(func=guarded("gravity", _run_gravity))
