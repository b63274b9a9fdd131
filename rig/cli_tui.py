"""``rig tui``: the technician's terminal UI on the rig (or the simulated rig)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rig.cli_types import speed_factor
from rig.diagnostics import DiagnosticError
from rig.paths import DEFAULT_RIG, DEFAULT_SENSORS, DEFAULT_SIM_RIG, REPO_ROOT

#: a simulated run in the TUI is capped at this many times real time: fast, but a person can follow it
DEFAULT_SIM_SPEED = 20.0


def _procedures_dir() -> Path:
    # relative paths when started in the repository, so messages read as `rig validate` prints them
    local = Path("procedures")
    return local if local.is_dir() else REPO_ROOT / "procedures"


def cmd_tui(args: argparse.Namespace) -> int:
    """Open the TUI; exit 2 (no traceback) on a bad rig file or option."""
    from rig.config import load_rig
    from rig.kinds import registry as _kinds  # noqa: F401 - registers the instrument kinds a rig file may name

    rig_path = args.rig or (DEFAULT_SIM_RIG if args.sim else DEFAULT_RIG)
    try:
        rig = load_rig(rig_path)
    except DiagnosticError as exc:
        for d in exc.diagnostics:
            print(d, file=sys.stderr)
        return 2
    if args.sim and not rig.simulated:
        print(f"{rig_path}:1:1: --sim needs a simulated rig file (simulated: true)", file=sys.stderr)
        return 2
    if args.speed is not None and not rig.simulated:
        print("--speed:1:1: --speed only applies to a simulated rig (--sim)", file=sys.stderr)
        return 2
    from rig.tui.app import SixcalApp, TuiConfig  # Textual is imported only for this command

    speed = (args.speed or DEFAULT_SIM_SPEED) if rig.simulated else None
    app = SixcalApp(TuiConfig(rig_path=rig_path, sensors_path=args.sensors, procedures_dir=args.procedures,
                              runs_dir=args.runs_dir, simulated=rig.simulated, speed=speed, seed=args.seed))
    try:
        code = app.run()
    finally:
        # however the app ended (a crash included), a run still going is aborted and waited for:
        # the process must not end with the heater on
        if app.bridge.active:
            print("the TUI ended during a run: aborting it and waiting for the rig's safe state...", file=sys.stderr)
            app.bridge.abort("the TUI ended")
            app.bridge.join()
    return int(code or 0)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``rig tui``."""
    p = sub.add_parser("tui", help="the technician's terminal UI: procedures, runs, rig panel, history")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--rig", type=Path, default=None, help=f"rig configuration (default {DEFAULT_RIG})")
    where.add_argument("--sim", action="store_true", help="the built-in simulated rig (config/rig.sim.yaml)")
    p.add_argument("--speed", type=speed_factor, default=None,
                   help=f"simulated runs at this many times real time (default {DEFAULT_SIM_SPEED:g})")
    p.add_argument("--runs-dir", type=Path, default=Path("runs"), help="where runs are stored (default runs/)")
    p.add_argument("--sensors", type=Path, default=DEFAULT_SENSORS, help="sensor inventory")
    p.add_argument("--procedures", type=Path, default=_procedures_dir(), help="procedure directory")
    p.add_argument("--seed", type=int, default=0, help="random seed of the simulated rig")
    p.set_defaults(func=cmd_tui)
