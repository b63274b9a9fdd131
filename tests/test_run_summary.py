"""The end-of-run summary, from a run directory's journal and results alone."""

from __future__ import annotations

import io
import json
from pathlib import Path

from rig.run_summary import print_summary, summary_lines


def _journal(run: Path, events: list[dict]) -> None:
    run.mkdir(parents=True)
    (run / "journal.jsonl").write_text("".join(json.dumps(e) + "\n" for e in events))


def test_summary_lists_results_trips_deviations_and_paths(tmp_path):
    run = tmp_path / "20261215T000000Z-x-0083"
    tilt = {"name": "tilt-HJY", "channels": "HJY", "file": "results/tilt-HJY.json", "scale_factor": 201020.0,
            "expanded_uncertainty": 388.0, "unit": "counts/(rad/s)"}
    far = dict(tilt, name="tilt-HJY-far", scale_factor=150000.0)  # 25 % below nominal: FAIL
    cert = {"name": "certificate", "number": "SXC-2026-000009", "files": {"pdf": "certificate-0083-SXC.pdf"},
            "verdicts": {"pass": 3, "marginal": 1, "fail": 0}}
    _journal(run, [
        {"ts": 100.0, "utc": "2026-12-15T00:00:00", "event": "run_start", "run_id": run.name, "procedure": "x",
         "sensor": "0083", "rig": "sim", "simulated": True, "speed": None, "parameters": {}, "actions": 9},
        {"ts": 110.0, "utc": "2026-12-15T00:00:10", "event": "prompt", "message": "Mount it", "choices": ["ready", "skip"]},
        {"ts": 111.0, "utc": "2026-12-15T00:00:11", "event": "answer", "message": "Mount it", "answer": "skip"},
        {"ts": 200.0, "utc": "2026-12-15T00:01:40", "event": "interlock", "name": "imu_stall",
         "message": "no IMU frame for 3.0 s", "reaction": "pause"},
        {"ts": 201.0, "utc": "2026-12-15T00:01:41", "event": "pause", "reason": "interlock imu_stall"},
        {"ts": 300.0, "event": "analysis", "method": "tilt", "status": "ok", "result": tilt},
        {"ts": 301.0, "event": "analysis", "method": "tilt", "status": "ok", "result": far},
        {"ts": 302.0, "event": "analysis", "method": "step", "status": "failed", "message": "no segment matches 'step/HNZ/*'"},
        {"ts": 303.0, "event": "analysis", "method": "certificate", "status": "ok", "result": cert},
        {"ts": 3700.0, "event": "run_end", "status": "completed", "message": ""},
    ])
    lines, pdf = summary_lines(run)
    text = "\n".join(lines)
    assert lines[0] == f"{run.name}: completed".join(["run ", ""])
    assert "took 1:00:00 (simulated clock)" in text
    assert "HJY  201020 ± 388 counts/(rad/s) (k = 2)  PASS" in text
    assert "150000 ± 388" in next(ln for ln in lines if "tilt-HJY-far" in ln) and text.count("FAIL:") == 0
    assert next(ln for ln in lines if "tilt-HJY-far" in ln).endswith("FAIL")
    assert "FAILED: no segment matches 'step/HNZ/*'" in text
    assert "SXC-2026-000009: 3 PASS, 1 MARGINAL, 0 FAIL" in text
    assert "interlock trips: 1" in text and "imu_stall: no IMU frame for 3.0 s (reaction pause)" in text
    assert "operator deviations: 2" in text and "answered 'skip' (not 'ready') to: Mount it" in text
    assert pdf == run / "certificate-0083-SXC.pdf"
    out, err = io.StringIO(), io.StringIO()
    print_summary(run, out=out, err=err)
    assert out.getvalue().splitlines() == [str(run), str(pdf)]  # stdout: the paths alone, run first
    assert err.getvalue().startswith(f"run {run.name}: completed")


def test_a_run_that_never_ended_says_so(tmp_path):
    run = tmp_path / "r"
    _journal(run, [{"ts": 1.0, "event": "run_start", "run_id": "r", "procedure": "x", "sensor": "0083", "rig": "sim",
                    "simulated": False, "speed": None, "parameters": {}, "actions": 1}])
    lines, pdf = summary_lines(run)
    assert "took unknown (no run_end)" in lines[1] and "results: none" in lines and pdf is None


def test_rig_run_ends_with_the_summary(tmp_path, capsys, monkeypatch):
    from rig.cli import main
    from rig.config import REPO_ROOT

    monkeypatch.chdir(REPO_ROOT)
    rc = main(["run", "procedures/self_noise.yaml", "--sim", "--sensor", "0083", "--yes", "--set", "duration=5 min",
               "--runs-dir", str(tmp_path / "runs")])
    captured = capsys.readouterr()
    assert rc == 0
    (run_dir,) = captured.out.splitlines()  # no certificate: the run directory alone
    assert Path(run_dir).is_dir()
    assert "allan-noise_ambient" in captured.err and "interlock trips: 0" in captured.err
    assert "FAILED" not in captured.err
    assert captured.err.index("operator deviations: 0") > captured.err.index("results (3;")
