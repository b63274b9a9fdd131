"""Names that become paths: analyze names, labels, procedure names, serials and
run ids are checked when the procedure is validated (``file:line:column``, exit 2), and where a file
is made from one it must stay inside its directory.

Unchecked, ``analyze: {name: ../run}`` would pass ``rig validate`` and overwrite ``run.json``, and a
``/`` or 300 characters in a procedure name, a serial or a label would pass validation and fail the run.
"""

from __future__ import annotations

import json
from datetime import UTC, datetime
from pathlib import Path

import pytest

from rig.cli import main
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG
from rig.engine.journal import read_journal
from rig.engine.recorder import Recorder
from rig.engine.runstore import new_run_id
from rig.names import MAX_NAME_LENGTH, UnsafeName, inside
from rig.procedure.plan import AnalyzeArgs, Plan
from tests.engine_runs import plan_for, run

REPO = Path(__file__).resolve().parent.parent
CHARS = "a name may have only letters, digits, '.', '_', '-' and '+'"


def validate(capsys, path, *extra: str) -> tuple[int, list[str]]:
    rc = main(["validate", str(path), "--rig", str(DEFAULT_SIM_RIG), *extra])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return rc, [line.replace(str(path), "F") for line in err.splitlines()]


def test_analyze_names_that_leave_the_results_folder_are_refused(write, capsys):
    p = write("p.yaml", """
        procedure: p
        requires: [imu]
        steps:
          - record: {duration: 1 min, label: noise/a}
          - analyze: {method: allan, segments: noise/a, name: ../../../../../x}
          - analyze: {method: psd, segments: noise/a, name: ../run}
          - analyze: {method: ord, segments: noise/a, name: .hidden}
        """)
    rc, lines = validate(capsys, p)
    assert rc == 2
    assert lines[:3] == [
        f"F:5:55: name: '../../../../../x' has '/': {CHARS} (it names the file results/<name>.json)",
        f"F:6:53: name: '../run' has '/': {CHARS} (it names the file results/<name>.json)",
        "F:7:53: name: '.hidden' starts with '.' (it names the file results/<name>.json)",
    ]


def test_procedure_names_with_a_slash_or_too_long_are_refused(write, capsys):
    for name, why in [("x/y", f"'x/y' has '/': {CHARS}"),
                      ("p" * 300, f"'{'p' * 37}...' is 300 characters long, more than {MAX_NAME_LENGTH}")]:
        p = write("p.yaml", f"procedure: {name}\nrequires: [imu]\nsteps:\n  - wait: 1 s\n")
        rc, lines = validate(capsys, p)
        assert (rc, lines[0]) == (2, f"F:1:12: procedure: {why} (the procedure's name is part of its runs' "
                                     "directory names)")


def test_a_serial_with_a_slash_in_the_sensors_file_is_refused(tmp_path, capsys):
    sensors = tmp_path / "sensors.yaml"
    sensors.write_text(DEFAULT_SENSORS.read_text().replace('serial: "0083"', 'serial: "00/83"', 1))
    rc, lines = validate(capsys, REPO / "procedures" / "self_noise.yaml", "--sensors", str(sensors),
                         "--sensor", "00/83")
    assert rc == 2
    line = next(n for n, text in enumerate(sensors.read_text().splitlines(), 1) if '"00/83"' in text)
    assert lines[0] == (f"{sensors}:{line}:13: sensors.5.serial: '00/83' has '/': {CHARS} (the serial names "
                        "the unit's runs, archive station and certificates)")


@pytest.mark.parametrize(("label", "expected"), [
    ("../../x", "F:14:45: label: 'noise/../../x' has the part '..': a part may not start with '.'"),
    ("a/", "F:14:45: label: 'noise/a/' has an empty part ('//', or '/' at an end)"),
    ("q" * 300, f"F:14:45: label: 'noise/{'q' * 31}...' is 306 characters long, more than {MAX_NAME_LENGTH}"),
], ids=["dot-dot", "empty-part", "300-characters"])
def test_a_label_filled_in_from_set_is_checked(capsys, label, expected):
    rc, lines = validate(capsys, REPO / "procedures" / "self_noise.yaml", "--set", f"label={label}")
    assert rc == 2 and lines[0] == expected


def test_a_long_label_also_makes_the_default_result_names_too_long(capsys):
    rc, lines = validate(capsys, REPO / "procedures" / "self_noise.yaml", "--set", f"label={'q' * 95}")
    assert rc == 2
    assert lines[0].startswith("F:14:45: label: 'noise/")
    assert lines[1] == (f"F:15:40: the result name made of method, channel and segments 'allan-noise_{'q' * 25}...'"
                        f" is 107 characters long, more than {MAX_NAME_LENGTH}: give the step a shorter 'name:'")


def test_a_segment_block_label_is_checked_after_substitution(write, capsys):
    p = write("p.yaml", """
        procedure: p
        parameters:
          where: {type: str, default: ok}
        requires: [imu]
        steps:
          - segment: {label: "tilt/{where}", steps: [wait: 1 s]}
        """)
    assert validate(capsys, p)[0] == 0
    rc, lines = validate(capsys, p, "--set", "where=../../etc")
    assert rc == 2 and lines[0] == "F:6:22: label: 'tilt/../../etc' has the part '..': a part may not start with '.'"


def test_labels_with_spaces_and_signs_are_still_labels(write, capsys):
    # a temperature's plain '{T}' is '45 degC', and a cold soak is 'soak/-10C'
    p = write("p.yaml", """
        procedure: p
        parameters:
          T: {type: temperature, default: -10 degC}
        requires: [imu]
        steps:
          - record: {duration: 1 s, label: "soak/{T:.0f}C/{T}"}
          - analyze: {method: allan, segments: "soak/{T}"}
        """)
    assert validate(capsys, p)[0] == 0
    assert AnalyzeArgs(method="allan", segments="soak/-10 degC").result_name == "allan-soak_-10_degC"


def test_default_result_names_of_shipped_patterns_are_unchanged():
    assert AnalyzeArgs(method="tilt", channel="HJY", segments="tilt/HJY/pos1").result_name == "tilt-HJY-tilt_HJY_pos1"
    assert AnalyzeArgs(method="temperature", segments="noise/*").result_name == "temperature-noise_all"
    assert AnalyzeArgs(method="allan", name="mine", segments="noise/*").result_name == "mine"
    assert AnalyzeArgs(method="cross-axis").result_name == "cross-axis"


def test_every_shipped_procedure_is_still_valid(capsys):
    for f in sorted((REPO / "procedures").glob("*.yaml")):
        assert main(["validate", str(f), "--sensor", "0083"]) == 0, capsys.readouterr().err


def test_run_ids_refuse_unsafe_procedure_names_and_serials(tmp_path):
    when = datetime(2026, 12, 14, 2, 15, tzinfo=UTC)
    assert new_run_id(tmp_path, "fog_tilt_table", "0083", when) == "20261214T021500Z-fog_tilt_table-0083"
    with pytest.raises(UnsafeName, match=r"procedure name '\.\./\.\./x' has '/'"):
        new_run_id(tmp_path, "../../x", "0083", when)
    with pytest.raises(UnsafeName, match="sensor serial 'a/b' has '/'"):
        new_run_id(tmp_path, "p", "a/b", when)


def test_inside_resolves_symlinks_that_lead_out(tmp_path):
    results = tmp_path / "run" / "results"
    results.mkdir(parents=True)
    (results / "elsewhere.json").symlink_to(tmp_path / "run.json")
    assert inside(results, "ok", "analysis result name", ".json") == results / "ok.json"
    with pytest.raises(UnsafeName, match="analysis result name 'elsewhere' would be outside .*: refused"):
        inside(results, "elsewhere", "analysis result name", ".json")
    with pytest.raises(UnsafeName, match="analysis result name '..' starts with '.'"):
        inside(results, "..", "analysis result name")


def test_the_recorder_refuses_a_station_code_that_is_a_path(tmp_path):
    from drivers.clock import RealClock

    with pytest.raises(UnsafeName, match="SEED station code 'I0/8' has '/'"):
        Recorder(tmp_path / "data", RealClock(), station="I0/8")


def test_a_plan_that_was_not_validated_still_cannot_write_outside_its_run(tmp_path):
    # a plan read back from a run directory (a hand edit, an older version) bypasses validation:
    # the analysis step refuses the name, the run's own files stay as they were
    plan = plan_for(tmp_path, """
        procedure: edited
        requires: [imu]
        steps:
          - record: {duration: 2 min, label: noise/a}
          - analyze: {method: allan, segments: noise/a, name: placeholder}
        """)
    edited = plan.model_dump(mode="json")
    edited["actions"][-1]["args"]["name"] = "../run"  # as a hand edit of the run's procedure.yaml would
    out = run(Plan.model_validate(edited), tmp_path)
    assert out.status == "completed", out.message
    failed = [e for e in read_journal(out.run_dir) if e.event == "analysis"]
    assert [(e.status, e.message) for e in failed] == [
        ("failed", f"analysis result name '../run' has '/': {CHARS}")]
    assert json.loads((out.run_dir / "run.json").read_text())["run_id"] == out.run_id
    assert sorted(p.name for p in (out.run_dir / "results").iterdir()) == []
