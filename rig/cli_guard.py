"""Shared by the ``rig analyze`` subcommands: bad input is one line on stderr and exit 2, never a traceback."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path


def guarded(name: str, run: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    """Wrap an analysis handler: missing files and bad input name the file (or channel) and exit 2.

    ``FILE@45`` (a file with its temperature) is checked as ``FILE``.
    """

    def handler(args: argparse.Namespace) -> int:
        from pydantic import ValidationError

        from analysis.io import AnalysisInputError

        files = [str(f) for f in getattr(args, "files", [])]
        for f in files:
            path = f.rsplit("@", 1)[0] if "@" in f and not Path(f).exists() else f
            if not Path(path).exists():
                print(f"rig analyze {name}: error: {path}: no such file or directory", file=sys.stderr)
                return 2
        try:
            return run(args)
        except (AnalysisInputError, ValidationError, ValueError, OSError) as exc:
            msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            if files and not any(f in msg for f in files):
                msg = f"{', '.join(files)}: {msg}"
            print(f"rig analyze {name}: error: {msg}", file=sys.stderr)
            return 2

    return handler
