"""``rig analyze`` subcommands for the methods beyond the reference method (the engine's
``rig/engine/analysis_beyond.py``): accelerometer-tilt, tilt-crosscheck, cross-axis,
earth-multiposition and gravity-multiposition.

Each takes one run directory: these methods need the journal's segments (tilt positions, the
orientations a multi-position label carries) and the run's own rig file and inventory, which is what
the engine's ``analyze`` step gives them; the command runs the same function. Heavy modules are
imported inside the handler, so ``rig --help`` does not pay for them.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

#: method → (help, default segment pattern, takes --channel)
_METHODS: dict[str, tuple[str, str, bool]] = {
    "accelerometer-tilt": ("HNX or HNY scale factor from the tilt steps of the perpendicular gyro's run",
                           "tilt/<HJY for HNX, HJX for HNY>/*", True),
    "tilt-crosscheck": ("per tilt step, the gyro angle against asin(da/g)", "tilt/<channel>/*", True),
    "cross-axis": ("gyro and accelerometer sensitivity matrices from the tilt and HNZ step runs", "tilt/*", False),
    "earth-multiposition": ("each gyro's scale factor and bias from several orientations", "earth-mp/*", False),
    "gravity-multiposition": ("each accelerometer's scale factor, bias and misalignment from several faces",
                              "earth-mp/*", False),
}


def _run(method: str, args: argparse.Namespace) -> int:
    from rig.calibration_context import CalibrationContext
    from rig.cli_analyze_common import print_json
    from rig.config import DEFAULT_SENSORS, load_sensors
    from rig.engine.analysis_beyond import make_method
    from rig.procedure.plan import Action, AnalyzeArgs
    from rig.run_input import load_meta
    from rig.run_segments import is_run_dir, load_segments

    run_dir = Path(args.files[0])
    if not is_run_dir(run_dir):
        raise ValueError(f"{run_dir}: not a run directory (no journal.jsonl): {method} needs the journal's segments")
    own = run_dir / "sensors.yaml"
    inventory = load_sensors(args.sensors or (own if own.is_file() else DEFAULT_SENSORS))
    sensor = inventory.get(load_meta(run_dir).sensor)
    ctx = CalibrationContext.from_file(args.rig) if args.rig else CalibrationContext.of_run(run_dir)
    action = Action(index=0, kind="analyze", source="rig analyze",
                    args=AnalyzeArgs(method=method, channel=getattr(args, "channel", None), segments=args.segment))
    result, channels = make_method(method, inventory, sensor)(action, run_dir, ctx, load_segments(run_dir), inventory)
    obj: dict[str, Any] = json.loads(result.model_dump_json(exclude={"figure"}))
    if args.json:
        obj["sources"] = [str(run_dir)]
        print_json(obj)
    else:
        print("\n".join(_human(method, channels, obj)))
    return 0


def _pm(value: float, budget: dict[str, Any] | None, fmt: str = ".6g") -> str:
    return f"{value:{fmt}}" if not budget else f"{value:{fmt}} ± {budget['expanded']:.2g}"


def _human(method: str, channels: str, obj: dict[str, Any]) -> list[str]:
    """A few lines per channel; ``--json`` gives everything."""
    lines = [f"{obj.get('method', method)} ({channels})"]
    if method == "gravity-multiposition":
        lines.append(f"  {len(obj['positions'])} faces, g = {obj['gravity']:g} m/s²")
        for ch, a in obj["accelerometers"].items():
            mis = ", ".join(f"{o} {m * 1e3:+.3f} ± {a['misalignment_expanded_rad'][o] * 1e3:.2g} mrad"
                            for o, m in a["misalignment_rad"].items())
            u_mg = a["bias_uncertainty"]["expanded"] / obj["gravity"] * 1e3
            lines.append(f"  {ch}: scale factor {a['uncertainty']['result']} counts/(m/s²), "
                         f"bias {a['bias_mg']:+.3f} ± {u_mg:.2g} mg; misalignment {mis}")
    elif method == "earth-multiposition":
        lines.append(f"  {len(obj['positions'])} orientations, latitude {obj['latitude_deg']:g}°")
        for ch, g in obj["gyros"].items():
            u_dh = g["bias_uncertainty"]["expanded"] * 180 / 3.141592653589793 * 3600
            lines.append(f"  {ch}: scale factor {g['uncertainty']['result']} counts/(rad/s), "
                         f"bias {g['bias_deg_h']:+.4f} ± {u_dh:.2g} deg/h")
    elif "uncertainty" in obj and obj.get("scale_factor") is not None:
        lines.append(f"  scale factor {obj['uncertainty']['result']} {obj.get('unit', '')}")
    else:
        lines.append("  (see --json for the whole result)")
    for ch, why in (obj.get("not_separable") or {}).items():
        lines.append(f"  {ch}: not separable: {why}")
    lines += [f"  note: {n}" for n in obj.get("notes", [])]
    return lines


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's subcommands to ``rig analyze``."""
    from rig.cli_guard import guarded

    for method, (text, pattern, channel) in _METHODS.items():
        p = sub.add_parser(method, help=f"{text} (beyond the reference method; a run directory)")
        p.add_argument("files", nargs=1, metavar="RUN_DIR", help="run directory")
        p.add_argument("--segment", default=None, metavar="PATTERN",
                       help=f"journal segments to use, shell-style (default {pattern!r})")
        p.add_argument("--json", action="store_true", help="one JSON object on stdout")
        p.add_argument("--rig", type=Path, default=None, help="rig file (default: the run's own rig.yaml)")
        p.add_argument("--sensors", type=Path, default=None,
                       help="sensor inventory (default: the run's own sensors.yaml)")
        if channel:
            p.add_argument("--channel", default=None, help="channel (default: the method's)")
        p.set_defaults(func=guarded(method, lambda a, m=method: _run(m, a)))
