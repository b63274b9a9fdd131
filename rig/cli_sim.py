"""``rig sim``: run the whole simulated rig on loopback ports until interrupted.

Prints one line per instrument, ``NAME URL`` (with ``--json`` one JSON object on one line), then
serves. The rig file (``config/rig.sim.yaml``) says which simulators run (the one each instrument's
driver brings) and chooses the controller profile, the multimeter codec, the IMU rate, the geometry
and the site; a URL ``socket://127.0.0.1:0`` means "any free port",
a fixed port is kept. SIGINT/SIGTERM stop every simulator cleanly.

Nobody turns the simulated sensor when a prompt of a run over TCP asks for it: ``rig sim`` takes the
operator's physical actions on a control channel (``rig/sim_control.py``, its address on stderr), and
``rig sim-mount URL --axis HJX --position 2`` sends one.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path
from typing import Any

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
    from rig.sim_control import control_url, serve_control
    from rig.sim_rig import rig_of, sensor_truth, simulated_rig

    clock = ScaledClock(speed=args.speed)
    config = rig_of(args.rig)
    rig = simulated_rig(config, clock, sensor_truth(args.sensor, args.sensors))
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    control: asyncio.Server | None = None
    try:
        urls = await rig.start()
        control = await serve_control(rig, "127.0.0.1", args.control_port)
        print(format_urls(urls, args.json), flush=True)
        print(f"rig sim: operator actions (rig sim-mount) at {control_url(control)}", file=sys.stderr, flush=True)
        for name, sim in rig.sims.items():
            tcp_url = getattr(sim, "tcp_url", None)
            if tcp_url:  # for Modbus/TCP tools such as ``mbpoll -m tcp``; the driver URL is the RTU one
                print(f"rig sim: {name} also as Modbus TCP at {tcp_url}", file=sys.stderr, flush=True)
        print(f"rig sim: sensor {args.sensor}, clock x{clock.speed:g} from {clock.now():.3f}; "
              "Ctrl-C stops", file=sys.stderr, flush=True)  # fmt: skip
        await stop.wait()
    finally:
        if control is not None:
            control.close()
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
    p.add_argument("--control-port", type=int, default=0,
                   help="loopback port of the operator's actions (default: any free port, printed on stderr)")
    p.set_defaults(func=_run_with_default_rig)

    m = sub.add_parser(
        "sim-mount",
        help="turn or remount the sensor of a running rig sim, as the operator would",
        description="Send one physical action to rig sim's control channel (its address is on rig sim's "
        "stderr): mount the simulated sensor with AXIS along the tilt axis, in position 1 or 2 (turned by "
        "180 degrees), on a set-up. On a real rig the operator does this when a prompt asks.",
    )
    m.add_argument("control", help="the control channel, socket://127.0.0.1:PORT")
    m.add_argument("--axis", required=True, help="the sensor axis along the tilt axis (HJX, HJY, HJZ or X, Y, Z)")
    m.add_argument("--position", type=int, default=1, choices=[1, 2], help="1: as marked; 2: turned by 180 degrees")
    m.add_argument("--setup", default="tilt_lever", choices=["tilt_lever", "tilt_direct", "vertical", "pier"],
                   help="where the sensor sits (default: tilt_lever, the bridge on the lever)")
    m.add_argument("--face", default=None, choices=["Zup", "Zdown", "Yup", "Ydown", "Xup", "Xdown"],
                   help="on the pier: the axis that points up")
    m.add_argument("--heading-deg", type=float, default=None, help="on the pier: the heading of the X axis")
    m.set_defaults(func=_mount)


def _mount(args: argparse.Namespace) -> int:
    import asyncio

    from rig.sim_control import send_action

    mount: dict[str, object] = {"setup": args.setup, "axis": args.axis, "position": args.position}
    if args.face is not None:
        mount["face"] = args.face
    if args.heading_deg is not None:
        mount["heading_deg"] = args.heading_deg
    try:
        reply = asyncio.run(send_action(args.control, {"mount": mount}))
    except (OSError, ValueError, TimeoutError) as exc:
        print(f"rig sim-mount: cannot reach rig sim at {args.control}: {exc}", file=sys.stderr)
        return 2
    if not reply.get("ok"):
        print(f"rig sim-mount: refused: {reply.get('error')}", file=sys.stderr)
        return 2
    print(describe_mount(reply["mount"]))
    return 0


def describe_mount(m: dict[str, Any]) -> str:
    """What ``rig sim-mount`` says it did, from the control channel's reply."""
    heading = f" at heading {m['heading_deg']:g} deg" if "heading_deg" in m else ""
    where = f"on the pier{heading}" if m["setup"] == "pier" else f"on {m['setup']}"
    turned = f", turned {m['roll_deg']:g} deg about X and {m['pitch_deg']:g} deg about Y" if (
        m["roll_deg"] or m["pitch_deg"]) else ""
    return f"rig sim-mount: {m['axis']} along the tilt axis, position {m['position']}, {where}{turned}"


def _run_with_default_rig(args: argparse.Namespace) -> int:
    if args.rig is None:
        try:
            from rig.paths import DEFAULT_SIM_RIG
        except ImportError:
            DEFAULT_SIM_RIG = None  # type: ignore[assignment]  # noqa: N806
        if DEFAULT_SIM_RIG is not None and Path(DEFAULT_SIM_RIG).exists():
            args.rig = str(DEFAULT_SIM_RIG)
    return run(args)
