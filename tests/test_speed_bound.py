"""``--speed`` has a lower bound: with ``--speed 1e-300`` a run would never end. Each case runs in a process of its own, so a regression fails on the timeout instead of
hanging the suite."""

from __future__ import annotations

import subprocess
import sys

import pytest

from rig.config import REPO_ROOT


@pytest.mark.parametrize("speed", ["1e-300", "0.009"])
def test_a_speed_below_a_hundredth_is_refused_before_a_run_exists(tmp_path, speed):
    # in a process of its own: a run that started would never end
    res = subprocess.run([sys.executable, "-m", "rig.cli", "run", "procedures/self_noise.yaml", "--sim",
                          "--sensor", "0083", "--speed", speed, "--runs-dir", str(tmp_path / "runs")],
                         cwd=REPO_ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert (f"rig run: error: argument --speed: must be at least 0.01 (100 s of real time per simulated "
            f"second), got '{speed}'") in res.stderr
    assert not (tmp_path / "runs").exists()


def test_a_batch_speed_below_a_hundredth_is_refused_at_its_place(tmp_path):
    batch = tmp_path / "batch.yaml"
    batch.write_text(f"- {{procedure: {REPO_ROOT / 'procedures' / 'self_noise.yaml'}, sensor: '0083', speed: 1e-300}}\n")
    res = subprocess.run([sys.executable, "-m", "rig.cli", "batch", str(batch), "--sim", "--runs-dir",
                          str(tmp_path / "runs")], cwd=REPO_ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert f"{batch}:1:" in res.stderr and "speed: Input should be greater than or equal to 0.01" in res.stderr
