"""``rig sim``: run the whole simulated rig on loopback ports until interrupted.

Prints one line per instrument, ``NAME URL`` (with ``--json`` one JSON object on one line), then
serves. The rig file (``config/rig.sim.yaml``) says which simulators run (the one each instrument's
driver brings) and chooses the controller profile, the multimeter codec, the IMU rate, the geometry
and the site; a URL ``socket://127.0.0.1:0`` means "any free port",
a fixed port is kept. SIGINT/SIGTERM stop every simulator cleanly.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path

from rig.cli_types import speed_factor

# the simulators (numpy) are imported when the rig is served; the parser states the default unit in
# words, tests/test_startup_imports.py checks it against rig.sim_rig.DEFAULT_SENSOR
DEFAULT_SENSOR_HELP = "0083"


def format_urls(urls: dict[str, str], as_json: bool) -> str:
    """``NAME URL`` lines, or one JSON object on one line."""
    if as_json:
        return json.dumps(urls, separators=(", ", ": "))
    return "\n".join(f"{name} {url}" for name, url in urls.items())


async def serve(args: argparse.Namespace) -> int:
    """Start the rig, print its URLs, serve until SIGINT/SIGTERM."""
    import asyncio

    from drivers.clock import ScaledClock
    from rig.sim_rig import rig_of, sensor_truth, simulated_rig

    clock = ScaledClock(speed=args.speed)
    config = rig_of(args.rig)
    rig = simulated_rig(config, clock, sensor_truth(args.sensor, args.sensors))
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    try:
        urls = await rig.start()
        print(format_urls(urls, args.json), flush=True)
        for name, sim in rig.sims.items():
            tcp_url = getattr(sim, "tcp_url", None)
            if tcp_url:  # for Modbus/TCP tools such as ``mbpoll -m tcp``; the driver URL is the RTU one
                print(f"rig sim: {name} also as Modbus TCP at {tcp_url}", file=sys.stderr, flush=True)
        print(f"rig sim: sensor {args.sensor}, clock x{clock.speed:g} from {clock.now():.3f}; "
              "Ctrl-C stops", file=sys.stderr, flush=True)  # fmt: skip
        await stop.wait()
    finally:
        await rig.stop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(sig)
    return 0


def run(args: argparse.Namespace) -> int:
    """Entry point of ``rig sim``."""
    import asyncio

    from rig.sim_rig import DEFAULT_SENSOR

    if args.sensor is None:
        args.sensor = DEFAULT_SENSOR
    if not args.speed > 0:
        print("rig sim: --speed must be > 0", file=sys.stderr)
        return 2
    try:
        return asyncio.run(serve(args))
    except (KeyError, ValueError, OSError) as exc:
        # str() of a KeyError is its repr, quotes and all: print the message itself
        print(f"rig sim: error: {exc.args[0] if isinstance(exc, KeyError) else exc}", file=sys.stderr)
        return 2


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``rig sim`` to the top-level subcommands."""
    p = sub.add_parser(
        "sim",
        help="run the simulated rig on loopback ports until interrupted",
        description="Serve the wire-level simulators of the rig file's instruments on loopback TCP for clients in "
        "other processes "
        "(rig run --rig FILE, mbpoll, a Zaber library). Unlike rig run --sim, which runs the simulators in "
        "process on virtual time, rig sim runs on scaled real time: its clients live outside this process, "
        "so it cannot stop the clock while they think, and --speed multiplies the wall clock.",
    )
    p.add_argument("--rig", default=None, help="simulated rig file (default: config/rig.sim.yaml if present)")
    p.add_argument(
        "--sensor", default=None, help=f"serial of the simulated IMU50 (default: {DEFAULT_SENSOR_HELP})"
    )
    p.add_argument(
        "--sensors", default=None, help="sensor inventory (default: config/sensors.yaml if present)"
    )
    p.add_argument("--speed", type=speed_factor, default=1.0,
                   help="simulated seconds per real second, on the wall clock (default: 1)")
    p.add_argument("--json", action="store_true", help="print the URLs as one JSON object on one line")
    p.set_defaults(func=_run_with_default_rig)


def _run_with_default_rig(args: argparse.Namespace) -> int:
    if args.rig is None:
        try:
            from rig.paths import DEFAULT_SIM_RIG
        except ImportError:
            DEFAULT_SIM_RIG = None  # type: ignore[assignment]  # noqa: N806
        if DEFAULT_SIM_RIG is not None and Path(DEFAULT_SIM_RIG).exists():
            args.rig = str(DEFAULT_SIM_RIG)
    return run(args)
