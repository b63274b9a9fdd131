"""Simulated rig on virtual time: wall time of a simulated day of self-noise, and of a whole campaign.

Targets (on the 2-core development machine): one simulated day of self-noise recording
(100 Hz, six channels, recorded and analysed) in under 30 s of wall time; the paper's campaign
(about six days of rig time) in under 3 minutes.

    .venv/bin/python bench/bench_sim.py                    # both
    .venv/bin/python bench/bench_sim.py --noise-hours 24   # the self-noise day only
    .venv/bin/python bench/bench_sim.py --noise-hours 0                       # the paper's campaign only
    .venv/bin/python bench/bench_sim.py --noise-hours 0 --campaign-set earth=6h  # what make demo runs

Each run goes through `rig run --sim` in a fresh process, as a user starts it; the wall time includes
start-up (about 2 s of imports). Simulated time is read back from the run's journal. Beside the wall
time it prints the CPU seconds of the rig's process (user + system; its two analysis workers, which
a forkserver starts, are not counted): on a machine shared with other work the wall time grows
with the load, the process's CPU time much less.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rig.engine.events import RunEnd
from rig.engine.journal import read_journal

REPO = Path(__file__).resolve().parent.parent


def _children_cpu() -> float:
    use = resource.getrusage(resource.RUSAGE_CHILDREN)
    return use.ru_utime + use.ru_stime


def run(procedure: str, sets: list[str], runs_dir: Path) -> tuple[float, float, str, float]:
    """(wall seconds, simulated seconds, status, CPU seconds) of one `rig run --sim`."""
    cmd = [sys.executable, "-m", "rig.cli", "run", procedure, "--sim", "--sensor", "0083", "--yes",
           "--runs-dir", str(runs_dir)]
    for s in sets:
        cmd += ["--set", s]
    t0, cpu0 = time.perf_counter(), _children_cpu()
    res = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - t0, _children_cpu() - cpu0
    # stdout: the run directory, then the certificate PDF where one was made
    dirs = [Path(line) for line in res.stdout.splitlines() if line and (Path(line) / "journal.jsonl").exists()]
    run_dir = dirs[-1] if dirs else None
    if run_dir is None:
        return wall, 0.0, f"exit {res.returncode}: {res.stderr[-500:]}", cpu
    events = list(read_journal(run_dir))
    simulated = events[-1].ts - events[0].ts
    status = next((e.status for e in reversed(events) if isinstance(e, RunEnd)), "unknown")
    return wall, simulated, status, cpu


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--noise-hours", type=float, default=24.0, help="self-noise duration (0: skip)")
    ap.add_argument("--campaign", default="procedures/campaign.yaml", help="campaign procedure ('' : skip)")
    ap.add_argument("--campaign-set", action="append", default=None, metavar="K=V",
                    help="overrides of the campaign (default: earth=59h, the paper's five days of earth reference)")
    args = ap.parse_args()
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        if args.noise_hours > 0:
            wall, sim, status, cpu = run("procedures/self_noise.yaml", [f"duration={args.noise_hours:g} h"], Path(tmp))
            target = 30.0 * args.noise_hours / 24.0
            print(f"self-noise {args.noise_hours:g} h simulated: {wall:.1f} s wall ({sim / wall:,.0f}x real time), "
                  f"{cpu:.1f} s CPU in the rig's process, status {status}; target < {target:.0f} s")
            ok &= status == "completed"
        if args.campaign and (REPO / args.campaign).exists():
            sets = ["earth=59h"] if args.campaign_set is None else args.campaign_set
            wall, sim, status, cpu = run(args.campaign, sets, Path(tmp))
            print(f"campaign {args.campaign}: {sim / 86400:.2f} simulated days in {wall:.1f} s wall "
                  f"({sim / wall:,.0f}x), {cpu:.1f} s CPU in the rig's process, status {status}; "
                  "target < 180 s for the paper's ~6 days")
            ok &= status == "completed"
        elif args.campaign:
            print(f"campaign {args.campaign}: not found, skipped")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
