"""The ``rig`` command line."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from rig import (
    cli_analyze_calibration,
    cli_analyze_methods,
    cli_analyze_noise,
    cli_certificate,
    cli_db,
    cli_list,
    cli_monitor,
    cli_run,
    cli_tui,
    cli_validate,
)
from rig.cli_sim import register as register_sim


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser, one subcommand per job."""
    parser = argparse.ArgumentParser(prog="rig", description="Sixcal: IMU50 calibration rig controller")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    cli_validate.register(sub)
    register_sim(sub)
    cli_run.register(sub)
    cli_certificate.register(sub)
    cli_db.register(sub)
    cli_list.register(sub)
    cli_tui.register(sub)
    cli_monitor.register(sub)

    analyze = sub.add_parser("analyze", help="analyse miniSEED recordings or a run directory")
    analyze_sub = analyze.add_subparsers(dest="analysis", required=True, metavar="ANALYSIS")
    cli_analyze_calibration.register(analyze_sub)
    cli_analyze_noise.register(analyze_sub)
    cli_analyze_methods.register(analyze_sub)  # every other method of the registry
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rig`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        # imported here, as the commands that use the index import it: the parser needs no pydantic
        from rig.engine.runstore import IndexUnavailable

        if not isinstance(exc, IndexUnavailable):
            raise
        # any command: a damaged, locked or too new index in one line, never a traceback
        print(f"rig {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
