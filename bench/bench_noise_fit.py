"""Coverage of the IEEE 952 fit: how often its intervals hold the truth, over independent recordings.

    .venv/bin/python bench/bench_noise_fit.py                       # 12 h and 6 h, 40 seeds each, 10 Hz
    .venv/bin/python bench/bench_noise_fit.py --hours 12 --seeds 80 --rate 100

Each recording is white rate noise N = 4e-6 rad/s·√s plus flicker rate noise of bias instability
B = 2e-7 rad/s (tests/noise_synth.py, not the simulator's generator). At 10 Hz the long τ that decide B
are those of 100 Hz, at a tenth of the cost. Printed per duration: how many B are estimates (the rest
are upper bounds), the mean and spread of B/B_true, the share within 10 %, the coverage of the 95 %
intervals (bounds included), and the median |B − B_true| / u (0.67 for honest normal errors); beside
them the paper's read-off σ_min/0.664 (where a flat section gives one).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from pathlib import Path
from types import ModuleType

import numpy as np

from analysis.allan import allan_deviation
from analysis.noise_types import identify_noise

N_TRUE = 4e-6
B_TRUE = 2e-7


def _synth() -> ModuleType:
    """The tests' noise generators (the repository root is not on the path of a script in bench/)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    return importlib.import_module("tests.noise_synth")


def one(hours: float, fs: float, seed: int) -> tuple[str, float | None, float | None, bool, float, float | None]:
    n = int(hours * 3600 * fs)
    rng = np.random.default_rng(seed)
    ns = _synth()
    y = ns.white_rate(n, fs, N_TRUE, rng) + ns.flicker_rate(n, fs, B_TRUE, rng)
    nt = identify_noise(allan_deviation(y, fs, unit="rad/s"), "rotation_rate")
    b, nn = nt.fit.get("B"), nt.fit.get("N")
    covered = (b.lower <= B_TRUE <= b.upper) if b.kind == "estimate" else B_TRUE <= b.upper
    return b.kind, b.value, b.u, covered, nn.value / N_TRUE, nt.bias_instability


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hours", type=float, action="append", help="recording length (default 12 and 6)")
    ap.add_argument("--seeds", type=int, default=40)
    ap.add_argument("--first-seed", type=int, default=1000)
    ap.add_argument("--rate", type=float, default=10.0, help="sampling rate, Hz")
    args = ap.parse_args()
    print(f"{'T':>5} {'seeds':>5} {'estimates':>9} {'mean B/B0':>9} {'sd':>6} {'within 10 %':>11} "
          f"{'coverage':>8} {'med |z|':>7} {'max |N/N0-1|':>12} {'read-off mean':>13} {'s':>5}")
    for hours in args.hours or [12.0, 6.0]:
        t0 = time.perf_counter()
        rows = [one(hours, args.rate, s) for s in range(args.first_seed, args.first_seed + args.seeds)]
        est = np.array([r[1] / B_TRUE for r in rows if r[0] == "estimate"])
        z = np.array([(r[1] - B_TRUE) / r[2] for r in rows if r[0] == "estimate"])
        ro = np.array([r[5] / B_TRUE for r in rows if r[5] is not None])
        n_err = max(abs(r[4] - 1.0) for r in rows)
        print(f"{hours:4g}h {len(rows):5d} {len(est):9d} {est.mean():9.3f} {est.std():6.3f} "
              f"{np.mean(np.abs(est - 1) < 0.1):10.0%} {np.mean([r[3] for r in rows]):8.1%} "
              f"{np.median(np.abs(z)):7.2f} {n_err:12.4f} {ro.mean() if ro.size else float('nan'):9.3f} ({ro.size:2d}) "
              f"{time.perf_counter() - t0:5.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
