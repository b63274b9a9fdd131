"""``rig analyze`` subcommands made from the method registry (rig/methods/registry.py): every method
without a command of its own (the reference method's and the self-noise analyses have theirs, with
their detection and PSD options) gets one that runs the engine's runner on a run directory.

These commands take one run directory: they need the journal's segments and the run's own rig file
and inventory, which is what the engine's ``analyze`` step gives them; the command runs the same
function. ``--set KEY=VALUE`` gives the method's own parameters, as a procedure step writes them.
Heavy modules are imported inside the handler, so ``rig --help`` does not pay for them.
"""

from __future__ import annotations

import argparse
import functools
import json
from pathlib import Path
from typing import Any

from rig.methods.registry import METHODS
from rig.methods.spec import MethodSpec


def _parameters(items: list[str]) -> dict[str, Any]:
    """``KEY=VALUE`` options as the keys of a procedure step (the values read as YAML scalars)."""
    from ruamel.yaml import YAML

    scalar = YAML(typ="safe", pure=True)
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"--set {item!r}: expected KEY=VALUE")
        out[key.strip()] = scalar.load(value)
    return out


def _run(spec: MethodSpec, args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from rig.calibration_context import CalibrationContext
    from rig.cli_analyze_common import print_json
    from rig.config import DEFAULT_SENSORS, load_sensors
    from rig.engine.method_call import run_method
    from rig.procedure.plan import AnalyzeArgs
    from rig.procedure.schema import ANALYZE_COMMON, Analyze
    from rig.run_input import load_meta
    from rig.run_segments import is_run_dir

    run_dir = Path(args.files[0])
    if not is_run_dir(run_dir):
        raise ValueError(f"{run_dir}: not a run directory (no journal.jsonl): {spec.name} needs the journal's segments")
    own = run_dir / "sensors.yaml"
    inventory = load_sensors(args.sensors or (own if own.is_file() else DEFAULT_SENSORS))
    sensor = inventory.get(load_meta(run_dir).sensor)
    ctx = CalibrationContext.from_file(args.rig) if args.rig else CalibrationContext.of_run(run_dir)
    # the step a procedure would write, validated as one
    try:
        step = Analyze.model_validate({"method": spec.name, "channel": getattr(args, "channel", None),
                                       "segments": args.segment, **_parameters(args.set)})
        params = step.parameter_model().model_validate(step.model_extra or {})
    except ValidationError as exc:
        first = exc.errors()[0]
        raise ValueError(f"--set {'.'.join(map(str, first['loc']))}: {first['msg']}") from None
    planned = AnalyzeArgs.of_step({k: getattr(step, k) for k in ANALYZE_COMMON}, params.model_dump())
    result, channels = run_method(spec, planned, run_dir, ctx, inventory, sensor)
    obj: dict[str, Any] = json.loads(result.model_dump_json(exclude={"figure"}))
    if args.json:
        obj["sources"] = [str(run_dir)]
        print_json(obj)
    else:
        print("\n".join(_human(spec.name, channels, obj)))
    return 0


def _human(method: str, channels: str, obj: dict[str, Any]) -> list[str]:
    """A few lines per channel; ``--json`` gives everything."""
    lines = [f"{obj.get('method', method)} ({channels})"]
    if "accelerometers" in obj and "positions" in obj:  # several faces
        lines.append(f"  {len(obj['positions'])} faces, g = {obj['gravity']:g} m/s²")
        for ch, a in obj["accelerometers"].items():
            mis = ", ".join(f"{o} {m * 1e3:+.3f} ± {a['misalignment_expanded_rad'][o] * 1e3:.2g} mrad"
                            for o, m in a["misalignment_rad"].items())
            u_mg = a["bias_uncertainty"]["expanded"] / obj["gravity"] * 1e3
            lines.append(f"  {ch}: scale factor {a['uncertainty']['result']} counts/(m/s²), "
                         f"bias {a['bias_mg']:+.3f} ± {u_mg:.2g} mg; misalignment {mis}")
    elif "gyros" in obj and "positions" in obj:  # several orientations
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
    """Add a subcommand to ``rig analyze`` for every registered method that has none yet."""
    from rig.cli_guard import guarded

    for spec in METHODS.values():
        if spec.name in sub.choices:
            continue
        patterns = " then ".join(repr(p) for p in spec.default_patterns())
        if spec.segment_channel:  # the channel's data in another channel's segments
            patterns = ", ".join(f"{' then '.join(map(repr, spec.default_patterns(c)))} for {c}"
                                 for c in spec.segment_channel)
        p = sub.add_parser(spec.name, help=f"{spec.help} (a run directory)")
        p.add_argument("files", nargs=1, metavar="RUN_DIR", help="run directory")
        p.add_argument("--segment", default=None, metavar="PATTERN",
                       help=f"journal segments to use, shell-style (default {patterns})")
        p.add_argument("--json", action="store_true", help="one JSON object on stdout")
        p.add_argument("--rig", type=Path, default=None, help="rig file (default: the run's own rig.yaml)")
        p.add_argument("--sensors", type=Path, default=None,
                       help="sensor inventory (default: the run's own sensors.yaml)")
        p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                       help="a parameter of the method, as a procedure's analyze step writes it")
        if spec.channels:
            p.add_argument("--channel", default=None, choices=spec.channels,
                           help=f"{spec.channels_what} (default: {spec.default_channel or 'every connected one'})")
        p.set_defaults(func=guarded(spec.name, functools.partial(_run, spec)))
