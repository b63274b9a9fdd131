"""The paper's tilt-table calibration on the simulated rig: 16 steps in two positions, sensor 0083 HJY."""

from __future__ import annotations

import json

from tests.engine_runs import plan_for, run


def test_tilt_table_two_positions_recovers_the_true_scale_factor(tmp_path):
    plan = plan_for(tmp_path, """
        procedure: tilt_both
        requires: [imu, table]
        steps:
          - include:
              file: {repo}/procedures/fog_tilt_table.yaml
              with: {{axis: HJY, steps: 16, dwell: 12 s}}
          - analyze: {{method: tilt, channel: HJY, segments: "tilt/HJY/pos?", name: tilt-HJY}}
        """.format(repo=__import__("rig.config").config.REPO_ROOT))
    out = run(plan, tmp_path)
    assert out.status == "completed", out.message
    result = json.loads((out.run_dir / "results" / "tilt-HJY.json").read_text())
    truth = 201082.0  # Table 2, sensor 0083, HJY: the simulator's true scale factor
    assert result["n_steps"] == 32
    assert abs(result["scale_factor"] - truth) / truth < 0.003
    assert result["uncertainty"]["expanded"] > 0
    per_position = json.loads((out.run_dir / "results" / "tilt-HJY-tilt_HJY_pos1.json").read_text())
    assert per_position["n_steps"] == 16
