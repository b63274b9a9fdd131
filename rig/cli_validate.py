"""``rig validate``: resolve a procedure against a rig and a sensor, print the plan or every error."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from rig.diagnostics import DiagnosticError
from rig.paths import DEFAULT_RIG, DEFAULT_SENSORS

if TYPE_CHECKING:
    from rig.config import SensorSpec
    from rig.procedure import Plan

# the models (pydantic) and the procedure resolver are imported when a plan is resolved, so that the
# parser, and ``--help``, start without them


def add_plan_arguments(p: argparse.ArgumentParser, *, rig_default: Path | None = DEFAULT_RIG,
                       rig_help: str = "rig configuration (default config/rig.yaml)") -> None:
    """The arguments every command that resolves a plan takes (validate, run)."""
    p.add_argument("procedure", type=Path, help="procedure file (procedures/*.yaml)")
    p.add_argument("--rig", type=Path, default=rig_default, help=rig_help)
    p.add_argument("--sensors", type=Path, default=DEFAULT_SENSORS, help="sensor inventory (default config/sensors.yaml)")
    p.add_argument("--sensor", help="serial number of the unit (e.g. 0083; rig run needs it); checks its 'nc' channels")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a procedure parameter (repeatable)")


def resolve_plan(args: argparse.Namespace, rig_path: Path) -> tuple[Plan, SensorSpec | None]:
    """Load rig, sensor and procedure of the command line; raises DiagnosticError with every problem found."""
    from rig.procedure.from_files import resolve_files

    return resolve_files(args.procedure, rig_path, sensors=args.sensors, sensor=args.sensor,
                         overrides=args.overrides)


def print_diagnostics(exc: DiagnosticError) -> None:
    """Every error on stderr, one ``file:line:column: message`` per line."""
    for d in exc.diagnostics:
        print(d, file=sys.stderr)
    n = len(exc.diagnostics)
    print(f"{n} error{'s' if n != 1 else ''}; nothing was run", file=sys.stderr)


def cmd_validate(args: argparse.Namespace) -> int:
    """Print the plan (exit 0) or every error (exit 2); never touches an instrument."""
    try:
        plan, _ = resolve_plan(args, args.rig)
    except DiagnosticError as exc:
        print_diagnostics(exc)
        return 2
    print(plan.render())
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``rig validate``."""
    p = sub.add_parser("validate", help="check a procedure against the rig and a sensor; print the plan and ETA")
    add_plan_arguments(p)
    p.set_defaults(func=cmd_validate)
