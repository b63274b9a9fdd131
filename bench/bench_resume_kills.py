"""A tilt run killed with SIGKILL at 20 moments of its life, each resumed: 16 steps per position?

``fog_tilt_table.yaml`` as shipped (HJY, 16 steps of 20 s in each of both positions) runs capped at
100x real time in a subprocess and is killed when its journal reaches each of the 20 moments that
``tests/kill_runs.py`` draws once from a seeded generator (5 s .. 840 s after its first action),
then resumed with ``rig resume``. For each: the steps measured and rejected per position, the step
windows the analysis sees, the scale factor against a clean run's (within the resumed result's U?),
the data the kill cost (the journal's last line minus where the archive ended), and whether the
restore moved the table outside every reopened window. ``tests/test_resume_kills.py`` runs three of
the moments; this runs all 20 (about 3-4 minutes on the 2-core machine).

    .venv/bin/python bench/bench_resume_kills.py
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from tests.kill_runs import KILL_MOMENTS, clean_run, inspect, resume, run_and_kill, tilt_results  # noqa: E402


def main() -> int:
    t0 = time.perf_counter()
    failures = 0
    with tempfile.TemporaryDirectory() as tmp:
        clean = tilt_results(clean_run(Path(tmp) / "clean"))
        print("clean run: " + ", ".join(f"pos{p} {r['scale_factor']:.0f} ({r['n_steps']} steps)"
                                         for p, r in clean.items()))
        print(f"{'kill at':>8}  {'last line':<14} {'from':>5}  {'steps pos1/pos2':<16} {'Δ pos1/pos2 (U)':<30} "
              f"{'lost':>6}  run again")
        for i, offset in enumerate(KILL_MOMENTS):
            killed = run_and_kill(Path(tmp) / f"k{i:02d}", offset, speed=100)
            res = resume(killed.run_dir)
            if res.returncode != 0:
                print(f"{offset:7.1f}s  resume failed (exit {res.returncode}): {res.stderr[-500:]}")
                failures += 1
                continue
            got = inspect(killed, clean)
            steps = "/".join(f"{n}+{r}" if r else f"{n}" for n, r in got.steps.values())
            diff = "/".join(f"{d:+.0f} ({u:.0f})" for d, u in got.difference.values())
            problems = got.problems()
            failures += bool(problems)
            print(f"{offset:7.1f}s  {got.last_event:<14} {got.restart:>5}  {steps:<16} {diff:<30} {got.loss:5.2f}s  "
                  f"{', '.join(got.redone) or '-'}" + (f"  PROBLEM: {'; '.join(problems)}" if problems else ""))
    print(f"{len(KILL_MOMENTS) - failures} of {len(KILL_MOMENTS)} resumed runs with {16} steps per position, "
          f"within U of the clean run, at most 10 s lost; {time.perf_counter() - t0:.0f} s")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
