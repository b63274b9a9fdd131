"""Each kind of mistake `rig validate` must catch, with a small bad file and the exact line:column."""

from __future__ import annotations

import textwrap

from rig.cli import main

SIM_RIG = "config/rig.sim.yaml"


def validate(capsys, path, *extra):
    rc = main(["validate", str(path), "--rig", SIM_RIG, *extra])
    out = capsys.readouterr()
    return rc, out.out, out.err


def errors_of(err: str, path) -> list[str]:
    return [line.replace(str(path), "F") for line in err.splitlines() if line.startswith(str(path)) or line.startswith("--")]


def test_yaml_syntax_error(write, capsys, monkeypatch, repo):
    monkeypatch.chdir(repo)
    p = write("p.yaml", """
        procedure: p
        steps:
          - wait: [10 s
          - wait: 5 s
        """)
    rc, out, err = validate(capsys, p)
    assert rc == 2 and out == ""
    assert errors_of(err, p) == ["F:4:9: YAML syntax error: expected ',' or ']', but got ':'"]


def test_unknown_action_instrument_and_parameter(write, capsys, monkeypatch, repo):
    monkeypatch.chdir(repo)
    p = write("p.yaml", """
        procedure: p
        parameters:
          dwell: {type: duration, default: 10 s}
        requires: [imu, table, oven]
        steps:
          - jump: 3
          - table.fly: {}
          - heater.set: {setpoint: 40 degC}
          - record: {duration: "{dwel}"}
        """)
    rc, _, err = validate(capsys, p)
    assert rc == 2
    got = errors_of(err, p)
    assert "F:4:24: unknown instrument 'oven' (rig 'FFB tilt/step rig (simulated)' has imu, table, temperature, multimeter)" in got
    assert any(e.startswith("F:6:5: unknown action 'jump'") for e in got)
    assert any(e.startswith("F:7:5: unknown action 'table.fly' (table is a step_table; its actions: table.home") for e in got)
    assert any(e.startswith("F:8:5: unknown instrument 'heater' in 'heater.set'") for e in got)
    assert any(e.startswith("F:9:24: unknown parameter 'dwel' in '{dwel}'") for e in got)
    assert len(got) == 5  # every error, not just the first


def test_unknown_parameter_on_the_command_line(write, capsys, monkeypatch, repo):
    monkeypatch.chdir(repo)
    p = write("p.yaml", """
        procedure: p
        parameters:
          dwell: {type: duration, default: 10 s}
        requires: [imu]
        steps:
          - record: {duration: "{dwell}"}
        """)
    rc, _, err = validate(capsys, p, "--set", "dwel=5 s")
    assert rc == 2
    assert "--set:1:1: unknown parameter 'dwel' (this procedure's parameters: dwell)" in err


def test_missing_required_parameter(write, capsys, monkeypatch, repo):
    monkeypatch.chdir(repo)
    p = write("p.yaml", """
        procedure: p
        parameters:
          setpoint: {type: temperature}
        requires: [temperature]
        steps:
          - temperature.set: {setpoint: "{setpoint}"}
        """)
    rc, _, err = validate(capsys, p)
    assert rc == 2
    assert errors_of(err, p) == ["F:3:3: missing required parameter 'setpoint' (give it with --set setpoint=...)"]
    rc, out, _ = validate(capsys, p, "--set", "setpoint=30 degC")
    assert rc == 0 and "setpoint 30 degC" in out


def test_units_missing_unknown_and_wrong(write, capsys, monkeypatch, repo):
    monkeypatch.chdir(repo)
    p = write("p.yaml", """
        procedure: p
        requires: [imu, table]
        steps:
          - wait: 10
          - record: {duration: 3 fortnights}
          - table.step: {height: 5 s}
        """)
    rc, _, err = validate(capsys, p)
    assert rc == 2
    got = errors_of(err, p)
    assert got[0].startswith("F:4:11: duration: missing unit: 10 is a bare number, expected a duration")
    assert got[1].startswith("F:5:24: duration: unknown unit 'fortnights' in '3 fortnights'")
    assert got[2].startswith("F:6:26: height: '5 s' is a duration, expected a length")


def test_setpoint_above_safety_limit_and_table_travel(write, capsys, monkeypatch, repo):
    monkeypatch.chdir(repo)
    p = write("p.yaml", """
        procedure: p
        requires: [table, temperature]
        steps:
          - temperature.set: {setpoint: 75 degC}
          - table.move_to: {position: 25 mm}
        """)
    rc, _, err = validate(capsys, p)
    assert rc == 2
    got = errors_of(err, p)
    assert got[0] == (
        "F:4:33: setpoint 75 degC is above the maximum chamber temperature 58 degC (safety.max_chamber_temperature)"
    )
    assert got[1].startswith("F:5:31: table would move to 25 mm, outside the travel limits -10..10 mm")


def test_nc_channel_on_the_chosen_sensor(write, capsys, monkeypatch, repo):
    monkeypatch.chdir(repo)
    p = write("p.yaml", """
        procedure: p
        parameters:
          axis: {type: channel, default: HJX}
        requires: [imu]
        steps:
          - analyze: {method: tilt, channel: "{axis}"}
          - analyze: {method: gravity, channel: HNZ}
        """)
    rc, _, _ = validate(capsys, p, "--sensor", "0337")  # 0337: HNZ not connected
    rc, _, err = validate(capsys, p, "--sensor", "0337")
    assert rc == 2
    assert errors_of(err, p) == ["F:7:41: channel HNZ is 'nc' (not connected) on sensor 0337"]
    rc, _, err = validate(capsys, p, "--sensor", "0025", "--set", "axis=HJY")
    assert rc == 2
    assert "--set:1:1: channel HJY is 'nc' (not connected) on sensor 0025" in err
    assert "F:6:38: channel HJY is 'nc' (not connected) on sensor 0025" in errors_of(err, p)


def test_an_analysis_on_the_wrong_kind_of_channel(write, capsys, monkeypatch, repo):
    # a gyro method on an accelerometer (or the other way round) would report a scale factor in the
    # wrong unit; it is refused where it is written
    monkeypatch.chdir(repo)
    p = write("p.yaml", """
        procedure: p
        requires: [imu]
        steps:
          - analyze: {method: gravity, channel: HJX}
          - analyze: {method: tilt, channel: HNZ}
          - analyze: {method: accelerometer-tilt, channel: HNZ}
          - analyze: {method: allan, channel: HNZ}
        """)
    rc, _, err = validate(capsys, p)
    assert rc == 2
    assert errors_of(err, p) == [
        "F:4:41: channel: analysis 'gravity' needs an accelerometer channel (HNX, HNY, HNZ), got HJX",
        "F:5:38: channel: analysis 'tilt' needs a gyro channel (HJX, HJY, HJZ), got HNZ",
        "F:6:52: channel: analysis 'accelerometer-tilt' needs a horizontal accelerometer channel (HNX, HNY), got HNZ",
    ]


def test_include_cycle(write, capsys, monkeypatch, repo):
    monkeypatch.chdir(repo)
    write("b.yaml", """
        procedure: b
        steps:
          - wait: 1 s
          - include: a.yaml
        """)
    a = write("a.yaml", """
        procedure: a
        steps:
          - include: b.yaml
        """)
    rc, _, err = validate(capsys, a)
    assert rc == 2
    b = a.parent / "b.yaml"
    lines = [line for line in err.splitlines() if "include cycle" in line]
    assert len(lines) == 1
    import os
    assert lines[0] == f"{os.path.relpath(b)}:4:14: include cycle: a.yaml -> b.yaml -> a.yaml"


def test_expired_reference_calibration(write, capsys, monkeypatch, repo):
    monkeypatch.chdir(repo)
    rig_text = (repo / SIM_RIG).read_text()
    rig = write("rig.yaml", rig_text.replace("calibration_due: 2027-04-20", "calibration_due: 2024-04-20"))
    line = next(i for i, t in enumerate(rig.read_text().splitlines(), 1) if "2024-04-20" in t)
    p = write("p.yaml", """
        procedure: p
        requires: [table]
        steps:
          - table.step: {direction: up}
        """)
    rc = main(["validate", str(p), "--rig", str(rig)])
    err = capsys.readouterr().err
    assert rc == 2
    assert f"{rig}:{line}:22: calibration of reference 'table_gauge'" in err
    assert f"expired on 2024-04-20 (needed by the step at {p}:4:5)" in err


def test_include_passes_parameters_and_checks_them(write, capsys, monkeypatch, repo):
    monkeypatch.chdir(repo)
    write("inner.yaml", """
        procedure: inner
        parameters:
          t: {type: duration}
        requires: [imu]
        steps:
          - record: {duration: "{t}", label: "noise/{t}"}
        """)
    outer = write("outer.yaml", """
        procedure: outer
        steps:
          - include: {file: inner.yaml, with: {t: 2 min}}
          - include: {file: inner.yaml}
          - include: {file: inner.yaml, with: {tt: 1 s}}
        """)
    rc, _, err = validate(capsys, outer)
    assert rc == 2
    got = errors_of(err, outer)
    assert got == [
        "F:4:14: missing required parameter 't' (give it in the include's 'with:')",
        "F:5:14: missing required parameter 't' (give it in the include's 'with:')",
        "F:5:40: unknown parameter 'tt' (this procedure's parameters: t)",
    ]
    fixed = write("outer.yaml", textwrap.dedent("""
        procedure: outer
        steps:
          - include: {file: inner.yaml, with: {t: 2 min}}
        """))
    rc, out, _ = validate(capsys, fixed)
    assert rc == 0 and "noise/2 min" in out and "ETA 0:02:00" in out
