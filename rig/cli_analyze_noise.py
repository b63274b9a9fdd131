"""``rig analyze`` subcommands for self-noise: allan, psd, temperature, ord, compare.

Each takes miniSEED files, folders and/or run directories. For a run directory the journal's segments
select the data (``--segment PATTERN``; by default the ambient recording ``noise/ambient``, else
``noise/baseline``, else ``noise/*``, as the engine's analyze steps). allan, psd and ord analyse one
recording: where the selection holds several (different labels: temperatures or conditions, or
different runs) each is analysed apart and the output says so; ``--pool`` pools them. Segments of
one recording are pooled, overlapping or touching ones merged (:mod:`analysis.selection`), and no
difference or PSD segment spans the time between two of them. ``--scale`` (counts per rad/s or per m/s²) gives
SI results; without it results are in counts. With ``--json`` exactly one JSON object goes to
stdout; progress and messages go to stderr. Bad input exits with status 2 and a message naming the
file or channel.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from analysis.paper_settings import (
    PAPER_CENTRES,
    PAPER_LOWPASS_HZ,
    PAPER_OVERLAP,
    PAPER_SEGMENT_SECONDS,
    TEMPERATURE_SEGMENT_SECONDS,
)
from analysis.selection import pieces_in, split_recordings
from rig.cli_analyze_common import (
    add_inputs,
    note,
    parse_floats,
    parse_lowpass,
    parse_taus,
    parse_time,
    print_json,
    run_scale,
    select_run_segments,
)
from rig.cli_guard import guarded
from rig.cli_types import positive_number
from rig.methods.registry import METHODS

if TYPE_CHECKING:
    from analysis.allan import AllanResult
    from analysis.io import Piece, Segment
    from analysis.noise_types import NoiseTypes
    from analysis.psd import PsdResult

# the analyses (numpy, scipy, ObsPy) are imported by the functions that run them, so that building the
# parser, and every other command, starts without them

ONE_RECORDING_DEFAULTS = METHODS["allan"].default_patterns()  # as the engine: the ambient recording first
DEFAULT_PATTERN = METHODS["temperature"].default_patterns()[0]  # noise/*: every temperature
INT32_FULL_SCALE = 2**31 - 1  # the recorder's clip level in counts


def _by_recording(args: argparse.Namespace, method: str) -> list[tuple[str, list[Piece]]]:
    """The recordings to analyse, each with the pieces of ``args.channel`` inside its segments: one per
    label (and run) of the selection, or all of them pooled with ``--pool``; plain files are one."""
    from analysis.self_noise import load_pieces
    from rig.run_segments import describe_labels, is_run_dir, load_segments

    sel = select_run_segments(args.files, args.segment, ONE_RECORDING_DEFAULTS)
    if sel.pattern is None:
        return [("", load_pieces(args.files, args.channel, None))]
    runs = [str(f) for f in args.files if is_run_dir(f)]
    groups: list[tuple[str, list[Segment]]] = []
    for r in runs:
        for label, segs in split_recordings(load_segments(r), sel.pattern, METHODS[method].one_recording):
            if segs:
                groups.append((f"{Path(r).name}:{label}" if len(runs) > 1 else label, segs))
    if getattr(args, "pool", False) or len(groups) <= 1:
        if len(groups) > 1:
            note(f"--pool: {len(groups)} recordings pooled into one analysis")
        return [(sel.pattern if len(groups) > 1 else groups[0][0], load_pieces(args.files, args.channel, sel.chosen))]
    note(f"{len(groups)} recordings match {sel.pattern!r} ({describe_labels([g for g, _ in groups])}): the noise "
         "differs between temperatures and set-ups, so each is analysed apart (--pool pools them)")
    return [(name, load_pieces(args.files, args.channel, segs)) for name, segs in groups]


def _load(args: argparse.Namespace, method: str) -> list[Piece]:
    """The pieces of one recording: refused where the selection holds several and --pool is not given."""
    from analysis.io import AnalysisInputError

    recs = _by_recording(args, method)
    if len(recs) > 1:
        raise AnalysisInputError(f"{len(recs)} recordings match ({', '.join(n for n, _ in recs)}): name one "
                                 "with --segment, or give --pool")
    return recs[0][1]


def _emit(args: argparse.Namespace, results: list[tuple[str, dict[str, Any], list[str]]]) -> int:
    """Print one recording's JSON object or lines, or, for several, one object keyed by recording and
    the lines of each under its name."""
    if args.json:
        print_json(results[0][1] if len(results) == 1 else {"recordings": {n: obj for n, obj, _ in results}})
        return 0
    if len(results) == 1:
        print("\n".join(results[0][2]))
        return 0
    print("\n\n".join("\n".join([f"== recording {n} ==", *lines]) for n, _, lines in results))
    return 0


# ----------------------------------------------------------------------------------------- allan
def allan_json(res: AllanResult, nt: NoiseTypes) -> dict[str, Any]:
    """The JSON object of ``rig analyze allan``: τ, OADEV and MDEV with their 68 % bounds, α per τ, the
    noise-type sections, the fitted IEEE 952 coefficients (each an estimate with u and its 95 % interval,
    or an upper bound, with its τ range) and, for comparison with the paper, the values read at a slope."""
    fit = nt.fit
    return {
        "taus": res.taus, "adev": res.adev, "mdev": res.mdev,
        "adev_ci": [[lo, hi] for lo, hi in res.adev_ci],
        "mdev_ci": [[lo, hi] for lo, hi in zip(res.mdev_lo, res.mdev_hi, strict=True)],
        "alpha": res.alpha, "alpha_method": res.alpha_method,
        "segments": [{"tau_min": s.tau_min, "tau_max": s.tau_max, "slope": s.slope, "mdev_slope": s.mdev_slope,
                      "noise_type": s.noise_type, "alpha": s.psd_slope} for s in nt.sections],
        "coefficients": None if fit is None else {k: c.model_dump(mode="json") for k, c in fit.coefficients.items()},
        "fit": None if fit is None else fit.model_dump(mode="json", exclude={"coefficients"}),
        "read_off": {"arw": nt.arw, "bias_instability": nt.bias_instability,
                     "bias_instability_tau": nt.bias_instability_tau, "rrw": nt.rrw},
        "unit": res.unit,
    }


def _allan_of(args: argparse.Namespace, name: str, pieces: list[Piece]) -> tuple[str, dict[str, Any], list[str]]:
    from analysis.allan import allan_deviation
    from analysis.noise_types import identify_noise
    from analysis.self_noise import channel_quantity, channel_unit
    from rig.engine.progress import FractionProgress

    unit = channel_unit(args.channel, args.scale)
    prog = FractionProgress(f"allan {args.channel}" + (f" {name}" if name else ""))
    res = allan_deviation([p.data for p in pieces], pieces[0].sampling_rate, taus=parse_taus(args.taus),
                          data_type=args.data_type, scale=args.scale or 1.0, unit=unit, progress=prog)
    prog.done()
    nt = identify_noise(res, channel_quantity(args.channel))
    lines = [f"Allan deviation of {args.channel} ({res.n_samples} samples in {res.n_pieces} piece(s), "
             f"{res.sampling_rate:g} Hz), unit {unit}" + ("" if args.scale else " (no --scale: counts)"),
             f"{'tau s':>10} {'OADEV':>12} {'68 % CI':>27} {'MDEV':>12} {'alpha':>5}"]
    for t, a, lo, hi, md, al in zip(res.taus, res.adev, res.adev_lo, res.adev_hi, res.mdev, res.alpha, strict=True):
        lines.append(f"{t:10.4g} {a:12.5g} [{lo:12.5g}, {hi:12.5g}] {md:12.5g} {al:5d}")
    lines.append("sections:")
    for s in nt.sections:
        mod = f", MDEV slope {s.mdev_slope:+.2f}" if s.mdev_slope is not None else ""
        lines.append(f"  τ {s.tau_min:g}–{s.tau_max:g} s: slope {s.slope:+.3f} → {s.rounded_slope:+.1f}{mod}: "
                     f"{s.noise_type}")
    lines += nt.human_lines()
    return name, allan_json(res, nt), lines


def _run_allan(args: argparse.Namespace) -> int:
    return _emit(args, [_allan_of(args, name, pieces) for name, pieces in _by_recording(args, "allan")])


# ------------------------------------------------------------------------------------------- psd
def _psd_of(args: argparse.Namespace, pieces: list[Piece], segment_seconds: float) -> PsdResult:
    from analysis.psd import welch_psd
    from analysis.self_noise import channel_unit
    from rig.engine.progress import FractionProgress

    prog = FractionProgress(f"psd {args.channel}")
    res = welch_psd([p.data for p in pieces], pieces[0].sampling_rate, segment_seconds=segment_seconds,
                    overlap=args.overlap, lowpass_hz=parse_lowpass(args.lowpass), scale=args.scale or 1.0,
                    unit=channel_unit(args.channel, args.scale), progress=prog)
    prog.done()
    return res


def _squared(unit: str, power: str = "²") -> str:
    """'(rad/s)²' rather than the ambiguous 'rad/s²'."""
    return f"({unit}){power}" if "/" in unit or "^" in unit else f"{unit}{power}"


def _psd_one(args: argparse.Namespace, name: str, pieces: list[Piece]) -> tuple[str, dict[str, Any], list[str]]:
    from analysis.psd import peaks_and_comb

    res = _psd_of(args, pieces, args.segment_seconds)
    peaks, comb = peaks_and_comb(res, min_prominence_db=args.min_prominence)
    obj = {
        "frequency": res.frequency, "psd": res.psd,
        "peaks": [{"frequency": p.frequency, "prominence_db": p.prominence_db} for p in peaks],
        "comb": None if comb is None else {
            "fundamental": comb.fundamental, "harmonics": [ln.frequency for ln in comb.lines],
            "orders": [ln.order for ln in comb.lines]},
        "unit": _squared(res.unit, "^2") + "/Hz",
    }
    lines = [f"PSD of {args.channel}: {res.n_segments} segments of {res.segment_seconds:g} s "
             f"({res.nperseg} samples), {100 * res.overlap:g} % overlap, {res.window}, low-pass "
             f"{'none' if res.lowpass_hz is None else f'{res.lowpass_hz:g} Hz'}; unit {_squared(res.unit)}/Hz"
             + ("" if args.scale else " (no --scale: counts)"),
             f"  white level 1-10 Hz: {res.level(1.0, 10.0):.4g} {_squared(res.unit)}/Hz "
             f"(√ = {math.sqrt(res.level(1.0, 10.0)):.4g} {res.unit}/√Hz)"]
    if comb is not None:
        lines.append(f"  comb: fundamental {comb.fundamental:.4f} Hz with {comb.n_harmonics} harmonics "
                     f"(orders {', '.join(str(ln.order) for ln in comb.lines)})")
    lines.append(f"  {len(peaks)} peak(s):" if peaks else "  no peaks")
    for p in sorted(peaks, key=lambda q: q.frequency):
        lines.append(f"    {p.frequency:9.4f} Hz  {p.prominence_db:5.1f} dB")
    return name, obj, lines


def _run_psd(args: argparse.Namespace) -> int:
    return _emit(args, [_psd_one(args, name, pieces) for name, pieces in _by_recording(args, "psd")])


# ----------------------------------------------------------------------------------- temperature
def _recordings(args: argparse.Namespace) -> list[tuple[str, float, float | None, list[Piece]]]:
    from analysis.io import AnalysisInputError, read_channel
    from rig.run_segments import is_run_dir, segment_temperature

    explicit = parse_floats(args.temperatures, "--temperatures") if args.temperatures else None
    plain: list[tuple[str, float | None]] = []
    out: list[tuple[str, float, float | None, list[Piece]]] = []
    for item in args.files:
        path, _, temp = item.rpartition("@") if "@" in item else (item, "", "")
        if is_run_dir(path):
            pieces = read_channel([path], args.channel)
            for s in select_run_segments([path], args.segment, [DEFAULT_PATTERN]).chosen or []:
                cut_pieces = pieces_in(pieces, [s])
                if not cut_pieces:
                    raise AnalysisInputError(f"{path}: segment {s.label}: no {args.channel} samples")
                mean, std = segment_temperature(path, s.label, s.start, s.end, note)
                out.append((s.label, mean, std, cut_pieces))
        else:
            try:
                plain.append((path, float(temp) if temp else None))
            except ValueError:
                raise AnalysisInputError(f"{item}: the temperature after @ must be a number") from None
    if explicit is not None and len(explicit) != len(plain):
        raise AnalysisInputError(f"--temperatures gives {len(explicit)} values for {len(plain)} plain file(s)")
    for i, (path, temp) in enumerate(plain):
        t = explicit[i] if explicit is not None else temp
        if t is None:
            raise AnalysisInputError(f"{path}: give its temperature as {path}@45 or with --temperatures")
        out.append((path, t, None, read_channel([path], args.channel)))
    return out


def _run_temperature(args: argparse.Namespace) -> int:
    from analysis.io import AnalysisInputError, Segment, require_live
    from analysis.self_noise import TemperatureSegment, temperature_of_pieces

    recs = _recordings(args)
    if len(recs) < 2:
        raise AnalysisInputError("temperature dependence needs recordings at two or more temperatures")
    for label, _, _, pieces in recs:
        require_live(max(pieces, key=lambda p: len(p.data)).data, f"{args.channel} ({label})")
    res = temperature_of_pieces(
        [ps for *_, ps in recs],
        [TemperatureSegment(segment=Segment(label=lab, start=ps[0].start, end=ps[-1].end), temperature=t,
                            temperature_std=sd) for lab, t, sd, ps in recs],
        args.channel, scale=args.scale, segment_seconds=args.segment_seconds, overlap=args.overlap,
        lowpass_hz=parse_lowpass(args.lowpass), length_seconds=args.length, centres=parse_floats(args.centres, "--centres"))
    note(f"each recording cut to the same length ({'--length' if args.length else 'the shortest'})")
    if args.json:
        print_json(res.model_dump())
        return 0
    lines = [f"Temperature dependence of {args.channel} (median √PSD per half-octave, {res.unit}"
             + ("" if args.scale else ", no --scale: counts") + ")"]
    for lab, t, s in zip(res.labels, res.temperatures, res.temperature_std, strict=True):
        lines.append(f"  {lab}: {t:.2f} °C" + (f" ± {s:.2f}" if s is not None else ""))
    for f in res.fits:
        err = f" ± {f.slope_std:.3g}" if f.slope_std is not None else ""
        lines.append(f"  {f.band_centre:8.4g} Hz: slope {f.slope:.3g}{err} {res.unit}/°C (n = {f.n})")
    print("\n".join(lines))
    return 0


# ------------------------------------------------------------------------------------------- ord
def _ord_one(args: argparse.Namespace, name: str, pieces: list[Piece]) -> tuple[str, dict[str, Any], list[str]]:
    from analysis.ord import operating_range
    from analysis.self_noise import channel_quantity

    psd = _psd_of(args, pieces, args.segment_seconds)
    peak, source = _clip(args)
    res = operating_range(psd, peak, quantity=channel_quantity(args.channel), clip_source=source)
    lines = [f"Operating range of {args.channel} ({res.convention}); clip {res.clip_peak:.4g} {res.unit} peak, "
             f"{res.clip_rms:.4g} {res.unit} RMS ({res.clip_source})",
             f"{'centre Hz':>10} {'noise RMS':>12} {'range dB':>9}"]
    for c, r, d in zip(res.band_centres, res.noise_rms, res.dynamic_range_db, strict=True):
        lines.append(f"{c:10.4g} {r:12.4g} {d:9.1f}")
    for lv in res.reference_levels:
        lines.append(f"  reference: {lv.name}: {lv.minimum:g}–{lv.maximum:g} {lv.unit} ({lv.kind})")
    return name, res.model_dump(), lines


def _clip(args: argparse.Namespace) -> tuple[float, str]:
    """The clip level (peak): --full-scale; in SI (--scale) the model's measuring range from the
    inventory's data sheet (the run's own, else config/sensors.yaml); else the recorder's int32 full scale."""
    if args.full_scale is not None:
        return args.full_scale, "--full-scale"
    if args.scale is not None:
        from rig.config import DEFAULT_SENSORS, load_sensors

        own = next((Path(f) / "sensors.yaml" for f in args.files if (Path(f) / "sensors.yaml").is_file()), None)
        r = load_sensors(own or DEFAULT_SENSORS).datasheet.measuring_range(args.channel)
        if r is not None:
            return r, "the model's measuring range (sensor inventory data sheet)"
    return (INT32_FULL_SCALE / (args.scale or 1.0),
            "int32 recorder full scale (2^31-1 counts); give --full-scale for the sensor's range")


def _run_ord(args: argparse.Namespace) -> int:
    note(f"clip level: {_clip(args)[1]}")
    return _emit(args, [_ord_one(args, name, pieces) for name, pieces in _by_recording(args, "ord")])


# --------------------------------------------------------------------------------------- compare
def _run_compare(args: argparse.Namespace) -> int:
    from analysis.io import AnalysisInputError
    from analysis.reference_compare import compare_with_self_noise, reference_psd

    pieces = _load(args, "psd")
    sensor = _psd_of(args, pieces, args.segment_seconds)
    for f in [*args.reference, args.inventory]:
        if not Path(f).exists():
            raise AnalysisInputError(f"{f}: no such file or directory")
    ref = reference_psd(args.reference, args.reference_channel or args.channel, args.inventory,
                        output=args.output, start=parse_time(args.start), end=parse_time(args.end),
                        segment_seconds=sensor.segment_seconds, overlap=sensor.overlap)
    res = compare_with_self_noise(sensor, ref)
    if args.json:
        print_json(res.model_dump())
        return 0
    bands = ", ".join(f"{a:.3g}–{b:.3g} Hz" for a, b in res.bands_above) or "nowhere"
    print(f"{args.reference_channel or args.channel} reference vs {args.channel} self-noise ({res.unit}/√Hz): "
          f"above the self-noise in {100 * res.fraction_above:.1f} % of the bins: {bands}")
    return 0


# -------------------------------------------------------------------------------------- register
def _common(p: argparse.ArgumentParser, one_recording: bool = True) -> None:
    if one_recording:
        add_inputs(p, " then ".join(ONE_RECORDING_DEFAULTS))
        p.add_argument("--pool", action="store_true",
                       help="pool every recording the segments match (different temperatures or runs) into "
                            "one analysis; without it each is analysed apart")
    else:
        add_inputs(p, DEFAULT_PATTERN)
    p.add_argument("--channel", required=True, help="channel code, e.g. HJX or HNZ")
    p.add_argument("--scale", type=positive_number, default=None, metavar="COUNTS_PER_UNIT",
                   help="scale factor, counts per rad/s (HJ*) or per m/s² (HN*); results in SI")


def _psd_options(p: argparse.ArgumentParser, segment_seconds: float) -> None:
    p.add_argument("--segment-seconds", type=positive_number, default=segment_seconds,
                   help=f"Welch segment length in seconds (default {segment_seconds:g})")
    p.add_argument("--overlap", type=float, default=PAPER_OVERLAP, help="segment overlap (default 0.7)")
    p.add_argument("--lowpass", default=str(PAPER_LOWPASS_HZ),
                   help="low-pass corner in Hz before the PSD, or 'none' (default 49)")


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's subcommands to ``rig analyze``."""
    p = sub.add_parser("allan", help=METHODS["allan"].help)
    _common(p)
    p.add_argument("--taus", default="octave", help="octave, log, or seconds like 1,10,100")
    p.add_argument("--data-type", choices=["rate", "angle"], default="rate",
                   help="rate (default) or angle (integrated) samples")
    p.set_defaults(func=guarded("allan", run_scale(_run_allan)))

    p = sub.add_parser("psd", help=METHODS["psd"].help)
    _common(p)
    _psd_options(p, PAPER_SEGMENT_SECONDS)
    p.add_argument("--min-prominence", type=float, default=3.0, help="peak prominence threshold, dB")
    p.set_defaults(func=guarded("psd", run_scale(_run_psd)))

    p = sub.add_parser("temperature", help=METHODS["temperature"].help)
    _common(p, one_recording=False)
    _psd_options(p, TEMPERATURE_SEGMENT_SECONDS)
    p.add_argument("--temperatures", default=None, help="°C of the plain files, in order, e.g. 15,25,45 "
                   "(or write FILE@45)")
    p.add_argument("--centres", default=",".join(f"{c:g}" for c in PAPER_CENTRES),
                   help="centre frequencies of the linear fits, Hz")
    p.add_argument("--length", type=float, default=None,
                   help="cut every recording to this many seconds (default: the shortest)")
    p.set_defaults(func=guarded("temperature", run_scale(_run_temperature)))

    p = sub.add_parser("ord", help=METHODS["ord"].help)
    _common(p)
    _psd_options(p, PAPER_SEGMENT_SECONDS)
    p.add_argument("--full-scale", type=positive_number, default=None, metavar="PEAK",
                   help="peak amplitude at which the channel clips, in SI (with --scale) or counts")
    p.set_defaults(func=guarded("ord", run_scale(_run_ord)))

    p = sub.add_parser("compare", help="reference (building) recording against the self-noise")
    _common(p)
    _psd_options(p, PAPER_SEGMENT_SECONDS)
    p.add_argument("--reference", nargs="+", required=True, help="miniSEED of the reference recording")
    p.add_argument("--inventory", required=True, help="StationXML of the reference recording")
    p.add_argument("--reference-channel", default=None, help="its channel (default: --channel)")
    p.add_argument("--output", default=None, help="ObsPy output after response removal (ACC, VEL, DEF)")
    p.add_argument("--start", default=None, help="start of the reference window (ISO time)")
    p.add_argument("--end", default=None, help="end of the reference window (ISO time)")
    p.set_defaults(func=guarded("compare", _run_compare))
