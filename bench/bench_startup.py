"""Start-up time of the ``rig`` command line: process start to exit, in fresh processes.

Each command is run ``--runs`` times through the ``rig`` console script of this interpreter's
environment, as an operator starts it; the best wall time is held against the target (0.3 s), and
the median wall time and the best CPU time (user + system of the child) are printed beside it, with
the machine's load average, since the wall time of a short process on a shared machine is mostly
waiting for a core.

The project's modules are byte-compiled first (``__pycache__``, as an installed package has them);
``--no-compile`` measures as the environment stands (with ``PYTHONDONTWRITEBYTECODE`` set every start
compiles them from source again). Exit status 1 if a command's best time is over the target, 2 if a
command failed.

    .venv/bin/python bench/bench_startup.py [--runs 15] [--target 0.3] [--no-compile] [--phases]
"""

from __future__ import annotations

import argparse
import compileall
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
RIG = Path(sys.executable).parent / "rig"
COMMANDS: list[list[str]] = [
    ["--help"],
    ["validate", "--help"],
    ["validate", "procedures/fog_tilt_table.yaml"],
]
PACKAGES = ("rig", "drivers", "analysis")

# where the CPU time of `rig validate` goes, step by step in one fresh interpreter (process time, s)
PHASES = """
import contextlib, io, json, sys, time
t = [time.process_time()]
import rig.cli
t.append(time.process_time())
from pydantic import BaseModel
t.append(time.process_time())
import rig.limits  # the first model class: pydantic's own set-up
t.append(time.process_time())
import rig.config, rig.procedure
t.append(time.process_time())
with contextlib.redirect_stdout(io.StringIO()):
    status = rig.cli.main(["validate", "procedures/fog_tilt_table.yaml"])
t.append(time.process_time())
assert status == 0
print(json.dumps([t[0]] + [b - a for a, b in zip(t, t[1:])]))
"""
PHASE_NAMES = ("Python's start", "rig.cli and its parser modules", "pydantic", "pydantic's first model class",
               "the rig file's, procedure's and kinds' models", "reading, validating and planning")


def run_once(argv: list[str]) -> tuple[float, float]:
    """Wall and CPU seconds of one ``rig`` process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    res = subprocess.run([str(RIG), *argv], cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         text=True, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if res.returncode != 0:
        raise RuntimeError(f"rig {' '.join(argv)} exited {res.returncode}: {res.stderr.strip()[-500:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=15, help="fresh processes per command (default 15)")
    ap.add_argument("--target", type=float, default=0.3, help="best wall time allowed, s (default 0.3)")
    ap.add_argument("--no-compile", action="store_true", help="do not byte-compile the project's modules first")
    ap.add_argument("--phases", action="store_true", help="also print where rig validate's CPU time goes")
    args = ap.parse_args()
    if not args.no_compile:
        for pkg in PACKAGES:
            compileall.compile_dir(str(REPO / pkg), quiet=1)
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}; {args.runs} runs each, "
          f"bytecode {'as it stands' if args.no_compile else 'compiled'}")
    worst = 0.0
    for argv in COMMANDS:
        try:
            run_once(argv)  # warm the file cache; not counted
            samples = [run_once(argv) for _ in range(args.runs)]
        except RuntimeError as exc:
            print(exc, file=sys.stderr)
            return 2
        walls = [w for w, _ in samples]
        best = min(walls)
        worst = max(worst, best)
        print(f"rig {' '.join(argv):<45} best {best:.3f} s  median {statistics.median(walls):.3f} s  "
              f"cpu {min(c for _, c in samples):.3f} s  {'ok' if best <= args.target else 'OVER'}")
    if args.phases:
        runs = [json.loads(subprocess.run([sys.executable, "-c", PHASES], cwd=REPO, capture_output=True,
                                          text=True, check=True).stdout) for _ in range(args.runs)]
        print("rig validate, CPU by phase (least of the runs):")
        for i, name in enumerate(PHASE_NAMES):
            print(f"  {name:<48} {min(r[i] for r in runs):.3f} s")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}; "
          f"target: best wall time <= {args.target:g} s")
    return 0 if worst <= args.target else 1


if __name__ == "__main__":
    sys.exit(main())
