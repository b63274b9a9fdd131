"""The stated uncertainties cover the simulator's truth: a small Monte Carlo of bench/bench_coverage.py.

Two units (0083 with the biases the paper's Tables 3 and 5 need, 0024 drawn within the data sheet) and
two seeds through the earth reference (two 1 h streams each): eight results per one-orientation method.
Before the budgets carried the bias, none of eight gravity results lay within its U (|z| up to 12); an
honest budget leaves at most two of eight outside (a 6 % chance at 95 % coverage), and a U inflated
four-fold would put every |z| below 0.08.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "bench" / "bench_coverage.py"


def _bench():
    spec = importlib.util.spec_from_file_location("bench_coverage", BENCH)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def coverage():
    bench = _bench()
    rows = bench.run_coverage(["0083", "0024"], [1, 2], ["earth"], {"earth": ["duration=1h"]})
    return {t["method"]: t for t in bench.coverage_table(rows)}


@pytest.mark.parametrize("method", ["gravity (one stream)", "earth rotation vertical (one stream)",
                                    "earth rotation horizontal (one stream)", "earth rotation total (one stream)"])
def test_one_orientation_results_cover_the_truth(coverage, method):
    t = coverage[method]
    assert t["n"] == 8 and t["indicative"] == 0
    assert t["n"] - t["within"] <= 2, t
    assert t["median_z"] >= 0.08, t


@pytest.mark.parametrize("method", ["certificate gravity", "certificate earth rotation (vertical)"])
def test_the_certificates_pooled_streams_cover_the_truth(coverage, method):
    t = coverage[method]
    assert t["n"] == 4 and t["n"] - t["within"] <= 1, t
    assert t["median_z"] >= 0.08, t
