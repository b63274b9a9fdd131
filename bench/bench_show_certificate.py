"""How long an operator waits for ``rig show`` and ``rig certificate`` of a campaign run.

The run directory (default: the newest ``*campaign*`` run under ``runs/``) is copied with its run index
into a scratch directory, so that nothing is written into it and every certificate of the bench draws
the same number; each command is run ``--runs`` times as a fresh ``rig`` process. A run recorded before
the engine wrote ``plan.json`` is measured as it stands (its 450 kB ``procedure.yaml`` parsed once) and
again with the ``plan.json`` the engine now writes (:meth:`rig.run_dir.RunDir.cache_plan`). The best wall
time is held against the targets (2 s and 5 s), and the best CPU time (user + system of the child) and
the load average are printed beside it: on a shared machine the wall time is mostly waiting for a core.
Exit status 1 if a best time is over its target, 2 if a command failed.

    .venv/bin/python bench/bench_show_certificate.py [RUN_DIR] [--runs 3]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
RIG = Path(sys.executable).parent / "rig"
TARGETS = {"show": 2.0, "certificate": 5.0}


def _newest_campaign(runs: Path) -> Path | None:
    found = sorted((p for p in runs.glob("*campaign*") if (p / "journal.jsonl").is_file()), key=lambda p: p.name)
    return found[-1] if found else None


def _timed(args: list[str], cwd: Path) -> tuple[float, float]:
    """(wall, CPU) seconds of one ``rig`` process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run([str(RIG), *args], cwd=cwd, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.exit(f"rig {' '.join(args)} failed ({done.returncode}):\n{done.stderr}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _measure(run: Path, index: Path | None, runs: int, scratch: Path) -> dict[str, tuple[float, float]]:
    out: dict[str, tuple[float, float]] = {}
    for command in TARGETS:
        best_wall = best_cpu = float("inf")
        for i in range(runs):
            if index is not None:  # the same index each time: the same certificate number, no growing history
                shutil.copyfile(index, run.parent / "index.sqlite")
            args = ["show", str(run)] if command == "show" else ["certificate", str(run), "--out",
                                                                   str(scratch / f"certs{i}")]
            wall, cpu = _timed(args, scratch)
            best_wall, best_cpu = min(best_wall, wall), min(best_cpu, cpu)
        out[command] = (best_wall, best_cpu)
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", nargs="?", type=Path, help="a campaign run directory (default: the newest under runs/)")
    p.add_argument("--runs", type=int, default=3, help="processes per command (the best is kept)")
    args = p.parse_args()
    source = args.run or _newest_campaign(REPO / "runs")
    if source is None or not (source / "journal.jsonl").is_file():
        print("no campaign run directory: give one (e.g. from `make demo`)", file=sys.stderr)
        return 2
    from rig.run_dir import RunDir

    with tempfile.TemporaryDirectory(prefix="bench_show_") as tmp:
        scratch = Path(tmp)
        (scratch / "runs").mkdir()
        run = scratch / "runs" / source.name
        shutil.copytree(source, run, symlinks=True, ignore=shutil.ignore_patterns("certificate-*"))
        index = source.parent / "index.sqlite"
        saved = scratch / "index.sqlite"
        if index.is_file():
            shutil.copyfile(index, saved)
        cases = []
        if not (run / "plan.json").is_file():
            cases.append(("as recorded (no plan.json: procedure.yaml parsed once)",
                          _measure(run, saved if index.is_file() else None, args.runs, scratch)))
            RunDir(run).cache_plan()
        cases.append(("with plan.json", _measure(run, saved if index.is_file() else None, args.runs, scratch)))
    size = (source / "procedure.yaml").stat().st_size / 1e3
    print(f"{source} (procedure.yaml {size:.0f} kB, journal {(source / 'journal.jsonl').stat().st_size / 1e6:.1f} MB)"
          f"; load average {' '.join(f'{x:.1f}' for x in os.getloadavg())}; best of {args.runs}")
    over = False
    for name, times in cases:
        print(f"  {name}:")
        for command, (wall, cpu) in times.items():
            ok = wall <= TARGETS[command]
            over |= not ok and name == cases[-1][0]
            print(f"    rig {command:<12} {wall:6.2f} s wall ({cpu:5.2f} s CPU)  target {TARGETS[command]:.0f} s "
                  f"{'ok' if ok else 'OVER'}")
    return 1 if over else 0


if __name__ == "__main__":
    sys.exit(main())
