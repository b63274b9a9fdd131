"""The end-of-run summary, from a run directory's journal and results alone."""

from __future__ import annotations

import io
import json
from pathlib import Path

from rig.run_summary import print_summary, summary_lines


def _journal(run: Path, events: list[dict]) -> None:
    run.mkdir(parents=True, exist_ok=True)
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
    assert "HJY 201020 ± 390 counts/(rad/s) (k = 2)  PASS" in text  # U to two significant digits
    assert "150000 ± 390" in next(ln for ln in lines if "tilt-HJY-far" in ln) and text.count("FAIL:") == 0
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


def test_the_summary_reports_the_gap_each_resume_left_in_every_channel(tmp_path):
    """The recorder counts the gaps of its own process; the one between a dead process's last sample
    and the resumed process's first is read from the archive at the resume's data ends."""
    from rig.engine.archive_files import archive_ends
    from tests.test_repair import T0, record

    run = tmp_path / "r"
    record(run / "data", 0, 2000)  # 20 s, then the process dies
    ends = archive_ends(run / "data")
    record(run / "data", 3000, 2000)  # the resumed process records from 30 s on
    _journal(run, [
        {"ts": T0, "event": "run_start", "run_id": "r", "procedure": "x", "sensor": "0083", "rig": "sim",
         "simulated": True, "speed": None, "parameters": {}, "actions": 9},
        {"ts": T0 + 26.0, "event": "resume", "after_index": 21, "crashed_at": T0 + 24.0, "data_end": ends,
         "redone": ["tilt/HJY/pos1/step05", "tilt/HJY/pos1/step06"], "missing": ["tilt/HJY/pos1/step04"],
         "missing_reason": "their data did not reach the disk before the prompt of step 20 was answered"},
        {"ts": T0 + 40.0, "event": "resume", "after_index": 30, "crashed_at": T0 + 39.0},  # an earlier version's
        {"ts": T0 + 60.0, "event": "recording", "frames": 2000, "written": 2000, "dropped": 0, "corrupted": 0,
         "gaps": 0},
        {"ts": T0 + 61.0, "event": "run_end", "status": "completed", "message": ""},
    ])
    lines, _ = summary_lines(run)
    assert "  recording: 2000 frames, 0 dropped, 0 corrupted, 1 gap(s) in the data (1 where the run was resumed)" in lines
    at = lines.index("resumes: 2")
    assert lines[at + 1] == (
        "  2025-12-06T05:47:06 after the process stopped at 05:47:04.00: the data end at 05:47:00.00, again from "
        "05:47:10.00: a gap of 10.00 s in each of HJX, HJY, HJZ, HNX, HNY, HNZ; went on from step 22, running again "
        "tilt/HJY/pos1/step05..06; lost for good: tilt/HJY/pos1/step04 (their data did not reach the disk before "
        "the prompt of step 20 was answered)")
    assert lines[at + 2].endswith("after the process stopped at 05:47:19.00: no account of the data (a resume "
                                  "before they were kept)")


def test_a_resumed_process_that_died_before_writing_leaves_one_gap_not_two(tmp_path):
    from rig.engine.archive_files import archive_ends
    from tests.test_repair import T0, record

    run = tmp_path / "r"
    record(run / "data", 0, 2000)
    ends = archive_ends(run / "data")
    record(run / "data", 3000, 2000)
    resume = {"event": "resume", "after_index": 21, "data_end": ends}
    _journal(run, [
        {"ts": T0, "event": "run_start", "run_id": "r", "procedure": "x", "sensor": "0083", "rig": "sim",
         "simulated": True, "speed": None, "parameters": {}, "actions": 9},
        {"ts": T0 + 22.0, "crashed_at": T0 + 21.0, **resume},
        {"ts": T0 + 29.0, "crashed_at": T0 + 28.0, **resume},  # its process died before it wrote a sample
        {"ts": T0 + 60.0, "event": "recording", "frames": 2000, "written": 2000, "dropped": 0, "corrupted": 0,
         "gaps": 0},
        {"ts": T0 + 61.0, "event": "run_end", "status": "completed", "message": ""},
    ])
    lines, _ = summary_lines(run)
    assert "1 gap(s) in the data (1 where the run was resumed)" in lines[2]
    assert lines[4].endswith("the data end at 05:47:00.00, and the resumed process stopped before it wrote any "
                             "(the next resume's gap); went on from step 22")
    assert "a gap of 10.00 s in each of" in lines[5]
