"""No silent fallback: an analysis of a run without the segments it needs is refused
with exit 2 and the labels the run does have, instead of analysing all data with exit 0."""

from __future__ import annotations

from pathlib import Path

import pytest

from drivers.virtual_time import run_virtual
from rig.cli import main
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG, REPO_ROOT, load_rig_doc, load_sensors
from rig.engine.operator import ScriptedOperator
from rig.procedure import load_plan
from rig.procedure.resolver import parse_overrides
from rig.run_segments import describe_labels
from rig.sessions import start_run


def _run(tmp: Path, name: str, overrides: list[str]) -> Path:
    rig, doc = load_rig_doc(DEFAULT_SIM_RIG)
    plan = load_plan(REPO_ROOT / "procedures" / name, rig, rig_doc=doc,
                     sensor=load_sensors(DEFAULT_SENSORS).get("0083"), overrides=parse_overrides(overrides))
    out = run_virtual(start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS, sensor_serial="0083",
                                runs_dir=tmp / "runs", operator=ScriptedOperator(), unattended=True))
    assert out.status == "completed", out.message
    return out.run_dir


@pytest.fixture(scope="module")
def tilt_run(tmp_path_factory) -> Path:
    return _run(tmp_path_factory.mktemp("tilt"), "fog_tilt_table.yaml", ["positions=1", "steps=2", "dwell=12 s"])


@pytest.fixture(scope="module")
def noise_run(tmp_path_factory) -> Path:
    return _run(tmp_path_factory.mktemp("noise"), "self_noise.yaml", ["duration=3 min"])


# every analysis that used to fall back to all data, with the segments it looks for by default
ON_A_TILT_RUN = [
    (["step", "--channel", "HNZ"], "'step/HNZ/*'"),
    (["allan", "--channel", "HJX"], "'noise/*'"),
    (["psd", "--channel", "HJX"], "'noise/*'"),
    (["ord", "--channel", "HJX"], "'noise/*'"),
    (["temperature", "--channel", "HJX"], "'noise/*'"),
    (["earth-rotation"], "'earth/*'"),
    (["gravity", "--channel", "HNZ"], "'earth/*'"),
]


@pytest.mark.parametrize(("argv", "wanted"), ON_A_TILT_RUN, ids=[a[0] for a, _ in ON_A_TILT_RUN])
def test_analysis_without_its_segments_is_refused_with_the_runs_labels(tilt_run, argv, wanted, capsys):
    rc = main(["analyze", *argv, str(tilt_run)])
    captured = capsys.readouterr()
    assert rc == 2
    assert captured.out == ""  # no result, not even a wrong one
    assert "no segment matches" in captured.err and wanted in captured.err
    assert "tilt/HJY/pos1, tilt/HJY/pos1/step01..02" in captured.err  # what the run does contain
    assert "analysing all data" not in captured.err


def test_tilt_on_a_noise_run_is_refused(noise_run, capsys):
    rc = main(["analyze", "tilt", str(noise_run), "--channel", "HJY"])
    err = capsys.readouterr().err
    assert rc == 2 and "no segment matches 'tilt/HJY/*'" in err and "noise/ambient" in err


def test_an_explicit_segment_that_matches_nothing_names_the_labels(noise_run, capsys):
    rc = main(["analyze", "allan", str(noise_run), "--channel", "HJX", "--segment", "noise/hot"])
    err = capsys.readouterr().err
    assert rc == 2 and "'noise/hot'" in err and "noise/ambient" in err


def test_the_analysis_still_runs_where_the_segments_are(noise_run, capsys):
    assert main(["analyze", "allan", str(noise_run), "--channel", "HJX", "--json"]) == 0
    assert capsys.readouterr().out.startswith("{")


def test_numbered_labels_are_folded():
    labels = ["tilt/HJY/pos1", "tilt/HJY/pos2", *[f"tilt/HJY/pos1/step{n:02d}" for n in range(1, 17)], "noise/35C"]
    assert describe_labels(labels) == "noise/35C, tilt/HJY/pos1..2, tilt/HJY/pos1/step01..16"
    assert describe_labels([]) == "none"


def test_the_engines_noise_step_refuses_a_pattern_that_matches_nothing(tmp_path):
    import json

    from tests.engine_runs import plan_for, run

    plan = plan_for(tmp_path, """
        procedure: mislabelled
        requires: [imu]
        steps:
          - record: {duration: 2 min, label: noise/a}
          - analyze: {method: allan, segments: noise/b}
        """)
    out = run(plan, tmp_path)
    events = [json.loads(ln) for ln in (out.run_dir / "journal.jsonl").read_text().splitlines()]
    (analysis,) = [e for e in events if e.get("event") == "analysis"]
    # before: an empty selection analysed the whole recording and reported it as noise/b
    assert analysis["status"] == "failed"
    assert "'noise/b'" in analysis["message"] and "noise/a" in analysis["message"]


def test_the_engines_noise_step_without_segments_reads_what_rig_analyze_reads(tmp_path, capsys):
    # both default to noise/*: a procedure's `analyze: {method: allan}` and `rig analyze allan RUN_DIR`
    # of its run agree, and neither takes in the tilt-like recording beside the noise
    import json

    from tests.engine_runs import plan_for, run

    plan = plan_for(tmp_path, """
        procedure: noise_beside_other_data
        requires: [imu]
        steps:
          - record: {duration: 2 min, label: noise/a}
          - record: {duration: 1 min, label: other/b}
          - analyze: {method: allan, name: allan}
        """)
    out = run(plan, tmp_path)
    assert out.status == "completed", out.message
    engine = json.loads((out.run_dir / "results" / "allan.json").read_text())["results"]["HJX"]
    capsys.readouterr()
    assert main(["analyze", "allan", str(out.run_dir), "--channel", "HJX", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert engine["allan"]["n_samples"] == 120 * 100  # noise/a only (before: all three minutes)
    assert engine["allan"]["adev"] == cli["adev"]
