"""Bad input of every kind an adversarial review found: a located error and exit 2.

Each case is a small file (or command-line value) and the exact ``line:column`` and message it must
get, where the easy failure is a traceback (exit 1), a silent acceptance, or an echo of a foreign
file.
"""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

import pytest

from rig.cli import main

REPO = Path(__file__).resolve().parent.parent
SIM_RIG = str(REPO / "config" / "rig.sim.yaml")


def validate(capsys, path, *extra) -> tuple[int, list[str]]:
    rc = main(["validate", str(path), "--rig", SIM_RIG, *extra])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return rc, [line.replace(str(path), "F") for line in err.splitlines()]


HEAD = "procedure: p\nrequires: [imu, table, temperature]\nsteps:\n"

# (id, the steps, the error line expected: F:line:col: message)
STEP_CASES = [
    ("wait-infinite", "  - wait: 1e999 s\n", "F:4:11: duration: '1e999 s' is not a finite duration"),
    ("wait-overflow", "  - wait: 1e308 d\n", "F:4:11: duration: '1e308 d' is not a finite duration"),
    ("wait-negative", "  - wait: -5 s\n", "F:4:11: duration: must be at least 0 s, got '-5 s'"),
    ("wait-too-long", "  - wait: 400 d\n", "F:4:11: duration: must be at most 3.16224e+07 s, got '400 d'"),
    ("record-negative", "  - record: {duration: -1 s}\n", "F:4:24: duration: must be more than 0 s, got '-1 s'"),
    ("record-zero", "  - record: 0 s\n", "F:4:13: duration: must be more than 0 s, got '0 s'"),
    ("tolerance-negative", "  - temperature.wait_stable: {tolerance: -1 K}\n",
     "F:4:42: tolerance: must be more than 0 K, got '-1 K'"),
    ("tolerance-zero", "  - temperature.wait_stable: {tolerance: 0 K}\n",
     "F:4:42: tolerance: must be more than 0 K, got '0 K'"),
    ("hold-negative", "  - temperature.wait_stable: {hold: -1 min}\n",
     "F:4:37: hold: must be at least 0 s, got '-1 min'"),
    ("setpoint-below-absolute-zero", "  - temperature.set: {setpoint: -300 degC}\n",
     "F:4:33: setpoint: must be at least -273.15 degC, got '-300 degC'"),
    ("step-height-zero", "  - table.step: {height: 0 mm}\n", "F:4:26: height: must be more than 0 m, got '0 mm'"),
    ("settle-negative", "  - table.step: {settle: -2 s}\n", "F:4:26: settle: must be at least 0 s, got '-2 s'"),
    ("prompt-no-choices", "  - prompt: {message: mount it, choices: []}\n",
     "F:4:42: choices: List should have at least 1 item after validation, not 0"),
    ("python-tag", '  - wait: !!python/object/apply:os.system ["true"]\n',
     "F:4:11: YAML tag '!!python/object/apply:os.system' is not allowed: "
     "these files are plain data (mappings, lists, text, numbers)"),
    ("custom-tag", "  - wait: !secret 5 s\n",
     "F:4:11: YAML tag '!secret' is not allowed: these files are plain data (mappings, lists, text, numbers)"),
    ("deep-nesting", "  - wait: " + "[" * 5000 + "]" * 5000 + "\n",
     "F:4:72: nested more than 64 levels deep (limits.max_yaml_depth)"),
    ("repeat-huge", "  - repeat: {count: 1000000000, steps: [wait: 1 s]}\n",
     "F:4:21: repeat count 1000000000 is above 100000 (limits.max_repeat_count in the rig file)"),
    ("label-width", '  - record: {duration: 1 s, label: "{sensor:>2000000000}"}\n',
     "F:4:36: cannot fill in '{sensor:>2000000000}': width 2000000000 in '>2000000000' is above 256 "
     "(limits.max_label_width)"),
    ("label-precision", '  - record: {duration: 1 s, label: "{sensor:.999}"}\n',
     "F:4:36: cannot fill in '{sensor:.999}': precision 999 in '.999' is above 256 (limits.max_label_width)"),
    ("label-attribute", '  - record: {duration: 1 s, label: "{sensor.__class__.__base__.__subclasses__}"}\n',
     "F:4:36: cannot fill in '{sensor.__class__.__base__.__subclasses__}': "
     "'{sensor.__class__.__base__.__subclasses__}' is not a plain name: only {name} or {name:spec}, "
     "no attribute access, indexing or positional fields"),
    ("label-index", '  - record: {duration: 1 s, label: "{sensor[0]}"}\n',
     "F:4:36: cannot fill in '{sensor[0]}': '{sensor[0]}' is not a plain name: only {name} or {name:spec}, "
     "no attribute access, indexing or positional fields"),
    ("label-positional", '  - record: {duration: 1 s, label: "a{}"}\n',
     "F:4:36: cannot fill in 'a{}': '{}' is not a plain name: only {name} or {name:spec}, "
     "no attribute access, indexing or positional fields"),
    ("label-conversion", '  - record: {duration: 1 s, label: "{sensor!r}"}\n',
     "F:4:36: cannot fill in '{sensor!r}': '!r' conversions are not allowed; write {name} or {name:spec}"),
    ("label-nested-spec", '  - record: {duration: 1 s, label: "{sensor:{sensor}}"}\n',
     "F:4:36: cannot fill in '{sensor:{sensor}}': format spec '{sensor}' is not understood"),
    ("label-unbalanced", '  - record: {duration: 1 s, label: "{a"}\n',
     "F:4:36: cannot fill in '{a': expected '}' before end of string"),
    ("ruamel-int-crash", "  - wait: +_\n", "F:4:11: YAML error: this value cannot be read (quote it if it is text)"),
]


@pytest.mark.parametrize(("steps", "expected"), [c[1:] for c in STEP_CASES], ids=[c[0] for c in STEP_CASES])
def test_bad_step_is_located(steps, expected, tmp_path, capsys):
    p = tmp_path / "p.yaml"
    p.write_text(HEAD + steps, encoding="utf-8")
    rc, lines = validate(capsys, p)
    assert rc == 2
    assert expected in lines


def test_parameter_with_no_choices(write, capsys):
    p = write("p.yaml", """
        procedure: p
        parameters:
          axis: {type: channel, choices: []}
        steps:
          - wait: 1 s
        """)
    rc, lines = validate(capsys, p)
    assert rc == 2
    assert "F:3:34: parameters.axis.choices: List should have at least 1 item after validation, not 0" in lines


def test_a_good_label_format_still_works(write, capsys):
    p = write("p.yaml", """
        procedure: p
        parameters:
          T: {type: temperature, default: 45 degC}
        requires: [imu]
        steps:
          - repeat:
              count: 2
              steps:
                - record: {duration: 1 s, label: "soak/{T:.0f}C/{i:02d}/{T}"}
        """)
    rc = main(["validate", str(p), "--rig", SIM_RIG])
    out = capsys.readouterr().out
    assert rc == 0
    assert "soak/45C/01/45 degC" in out and "soak/45C/02/45 degC" in out


# ------------------------------------------------------------------------------------ encodings
ENCODING_CASES = [
    ("latin-1", "procedure: p\nsteps:\n  - wait: 5 s # café\n".encode("latin-1"),
     "F:3:20: not UTF-8 text: byte 0xe9 (Latin-1 or another legacy encoding?); save the file as UTF-8"),
    ("utf-16", "procedure: p\nsteps:\n  - wait: 5 s\n".encode("utf-16"), "F:1:1: file is UTF-16 text; save it as UTF-8"),
    ("utf-16-no-bom", "procedure: p\n".encode("utf-16-le"),
     "F:1:2: binary data (a NUL byte): expected UTF-8 text (a UTF-16 file looks like this too; save it as UTF-8)"),
    ("binary", b"procedure: p\nsteps: \x00\x01\x02\xff",
     "F:2:8: binary data (a NUL byte): expected UTF-8 text (a UTF-16 file looks like this too; save it as UTF-8)"),
    ("control-character", b"procedure: p\nsteps: [wait: \x07]\n",
     "F:2:15: YAML error: special characters are not allowed"),
]


@pytest.mark.parametrize(("content", "expected"), [c[1:] for c in ENCODING_CASES], ids=[c[0] for c in ENCODING_CASES])
def test_file_that_is_not_utf8_text(content, expected, tmp_path, capsys):
    p = tmp_path / "p.yaml"
    p.write_bytes(content)
    rc, lines = validate(capsys, p)
    assert rc == 2
    assert expected in lines


def test_utf8_with_bom_is_fine(tmp_path, capsys):
    p = tmp_path / "p.yaml"
    p.write_bytes("procedure: p\nsteps:\n  - wait: 5 s # café\n".encode("utf-8-sig"))
    assert main(["validate", str(p), "--rig", SIM_RIG]) == 0


# ------------------------------------------------------------------------------------- includes
@pytest.mark.parametrize("target", ["/proc/self/environ", "/etc/passwd", "../../../../../../../../etc/passwd"])
def test_include_outside_the_procedure_tree_is_not_read(target, tmp_path, capsys):
    d = tmp_path / "procs"
    d.mkdir()
    p = d / "p.yaml"
    p.write_text(f"procedure: p\nsteps:\n  - include: {target}\n", encoding="utf-8")
    rc, lines = validate(capsys, p)
    assert rc == 2
    assert lines[0] == (f"F:3:14: include '{target}' is outside the procedure's folder {d.resolve()} "
                        "(and the rig's include_path): not read")
    assert len(lines) == 2  # that one error and the summary: nothing of the file is echoed


def test_include_through_a_symlink_out_of_the_tree_is_refused(tmp_path, capsys):
    outside = tmp_path / "secret.yaml"
    outside.write_text("password: hunter2\n", encoding="utf-8")
    d = tmp_path / "procs"
    d.mkdir()
    (d / "link.yaml").symlink_to(outside)
    p = d / "p.yaml"
    p.write_text("procedure: p\nsteps:\n  - include: link.yaml\n", encoding="utf-8")
    rc, lines = validate(capsys, p)
    assert rc == 2
    assert "not read" in lines[0] and not any("password" in line or "hunter2" in line for line in lines)


def test_include_below_the_procedure_folder_and_on_the_rig_include_path(tmp_path, capsys):
    (tmp_path / "lib").mkdir()
    (tmp_path / "procs" / "sub").mkdir(parents=True)
    leaf = "procedure: leaf\nsteps:\n  - wait: 7 s\n"
    (tmp_path / "lib" / "shared.yaml").write_text(leaf, encoding="utf-8")
    (tmp_path / "procs" / "sub" / "inner.yaml").write_text(leaf, encoding="utf-8")
    p = tmp_path / "procs" / "p.yaml"
    p.write_text("procedure: p\nsteps:\n  - include: sub/inner.yaml\n  - include: ../lib/shared.yaml\n",
                 encoding="utf-8")
    rc, lines = validate(capsys, p)
    assert rc == 2 and len([x for x in lines if "outside the procedure's folder" in x]) == 1
    rig = tmp_path / "rig.yaml"
    text = Path(SIM_RIG).read_text(encoding="utf-8")
    assert "include_path: [../procedures]" in text
    rig.write_text(text.replace("include_path: [../procedures]", "include_path: [lib]"), encoding="utf-8")
    assert main(["validate", str(p), "--rig", str(rig)]) == 0
    assert capsys.readouterr().out.count("wait 7 s") == 2


def test_include_of_a_fifo_does_not_block(tmp_path, capsys):
    import os

    os.mkfifo(tmp_path / "pipe.yaml")
    p = tmp_path / "p.yaml"
    p.write_text("procedure: p\nsteps:\n  - include: pipe.yaml\n", encoding="utf-8")
    rc, lines = validate(capsys, p)
    assert rc == 2
    assert lines[0] == "F:3:14: include 'pipe.yaml' is not a regular file: not read"


def test_include_name_with_a_nul_byte(tmp_path, capsys):
    p = tmp_path / "p.yaml"
    p.write_text('procedure: p\nsteps:\n  - include: "a\\0b.yaml"\n', encoding="utf-8")
    rc, lines = validate(capsys, p)
    assert rc == 2
    assert lines[0].startswith("F:3:14: cannot use include 'a\x00b.yaml': ")


# ------------------------------------------------------------------------------ rig and sensors
RIG_CASES = [
    ("bridge-zero", "bridge_length: 405 mm", "bridge_length: 0 mm", "geometry.bridge_length: must be more than 0 m"),
    ("gravity-infinite", "gravity: 9.80782 m/s^2", "gravity: 1e999 m/s^2",
     "site.gravity: '1e999 m/s^2' is not a finite acceleration"),
    ("gravity-bare", "gravity: 9.80782 m/s^2", "gravity: 1e999", "site.gravity: missing unit"),
    ("gravity-not-earth", "gravity: 9.80782 m/s^2", "gravity: 98 m/s^2", "site.gravity: must be at most 9.9 m/s^2"),
    ("height-nan", "height_m: 521", "height_m: .nan", "site.height_m: Input should be a finite number"),
    ("sample-rate-zero", "sample_rate: 100 Hz", "sample_rate: 0 Hz",
     "instruments.imu.sample_rate: must be more than 0 Hz, got '0 Hz'"),
    ("speed-negative", "speed: 1 mm/s", "speed: -1 mm/s",
     "instruments.table.speed: must be more than 0 m/s, got '-1 mm/s'"),
    ("chunk-zero", "chunk: 300 s", "chunk: 0 s", "recording.chunk: must be more than 0 s, got '0 s'"),
    ("time-constant-nan", "time_constant: 10 min", "time_constant: .nan min", "instruments.temperature.time_constant: cannot read '.nan min' as a duration"),
]


@pytest.mark.parametrize(("old", "new", "message"), [c[1:] for c in RIG_CASES], ids=[c[0] for c in RIG_CASES])
def test_non_physical_rig_value_is_refused(old, new, message, tmp_path, capsys, repo):
    text = (repo / "config" / "rig.sim.yaml").read_text(encoding="utf-8")
    assert old in text
    rig = tmp_path / "rig.yaml"
    rig.write_text(text.replace(old, new, 1), encoding="utf-8")
    line_no = next(i for i, t in enumerate(rig.read_text(encoding="utf-8").splitlines(), 1) if new in t)
    col = rig.read_text(encoding="utf-8").splitlines()[line_no - 1].index(new.split(": ")[1]) + 1
    rc = main(["validate", str(repo / "procedures" / "self_noise.yaml"), "--rig", str(rig)])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    assert f"{rig}:{line_no}:{col}: {message}" in err


def test_rig_limits_block_is_checked(tmp_path, capsys, repo):
    rig = tmp_path / "rig.yaml"
    rig.write_text((repo / "config" / "rig.sim.yaml").read_text(encoding="utf-8")
                   + "limits:\n  max_yaml_depth: 10000\n  max_repeat_count: 0\n", encoding="utf-8")
    n = len(rig.read_text(encoding="utf-8").splitlines())
    rc = main(["validate", str(repo / "procedures" / "self_noise.yaml"), "--rig", str(rig)])
    err = capsys.readouterr().err
    assert rc == 2
    assert f"{rig}:{n - 1}:19: limits.max_yaml_depth: Input should be less than or equal to 200" in err
    assert f"{rig}:{n}:21: limits.max_repeat_count: Input should be greater than or equal to 1" in err


SENSOR_CASES = [
    ("duplicate-serial", '  - serial: "0083"\n    channels: {}\n', 'serial: "0083"',
     "duplicate sensor serial '0083' (first at line"),
    ("scale-zero", '  - serial: "9999"\n    channels:\n      HJX: {scale_factor: 0}\n', "scale_factor: 0",
     "sensors.{i}.channels.HJX.scale_factor: Input should be greater than 0"),
    ("scale-nan", '  - serial: "9999"\n    channels:\n      HJX: {scale_factor: .nan}\n', "scale_factor: .nan",
     "sensors.{i}.channels.HJX.scale_factor: Input should be a finite number"),
]


@pytest.mark.parametrize(("extra", "where", "message"), [c[1:] for c in SENSOR_CASES], ids=[c[0] for c in SENSOR_CASES])
def test_bad_sensor_inventory(extra, where, message, tmp_path, capsys, repo):
    text = (repo / "config" / "sensors.yaml").read_text(encoding="utf-8")
    n_sensors = text.count("  - serial:")
    sensors = tmp_path / "sensors.yaml"
    sensors.write_text(text.rstrip("\n") + "\n" + extra, encoding="utf-8")
    lines = sensors.read_text(encoding="utf-8").splitlines()
    line_no = max(i for i, t in enumerate(lines, 1) if where in t)
    col = lines[line_no - 1].index(where) + len(where.split(": ")[0]) + 3
    rc = main(["validate", str(repo / "procedures" / "self_noise.yaml"), "--rig", SIM_RIG,
               "--sensors", str(sensors), "--sensor", "0083"])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    assert f"{sensors}:{line_no}:{col}: {message.format(i=n_sensors)}" in err


# ------------------------------------------------------------------------- command-line values
@pytest.mark.parametrize("speed", ["0", "-5", "nan", "inf", "fast"])
def test_run_speed_refused_before_anything_is_created(speed, tmp_path, capsys, repo, monkeypatch):
    monkeypatch.chdir(repo)
    runs = tmp_path / "runs"
    with pytest.raises(SystemExit) as exc:
        main(["run", "procedures/self_noise.yaml", "--sim", "--sensor", "0083", "--yes",
              "--speed", speed, "--runs-dir", str(runs)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "argument --speed:" in err and repr(speed) in err and "Traceback" not in err
    assert not runs.exists()  # no run directory, no index row stuck at 'running'


@pytest.mark.parametrize("speed", ["0", "nan"])
def test_resume_speed_refused(speed, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["resume", str(tmp_path), "--speed", speed])
    assert exc.value.code == 2
    assert "argument --speed: must be a finite number above 0" in capsys.readouterr().err


@pytest.mark.parametrize("scale", ["nan", "0", "-5", "inf"])
@pytest.mark.parametrize("analysis", ["allan", "psd", "ord"])
def test_analyze_scale_refused(analysis, scale, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["analyze", analysis, str(tmp_path), "--channel", "HJX", "--scale", scale])
    assert exc.value.code == 2
    assert f"argument --scale: must be a finite number above 0, got '{scale}'" in capsys.readouterr().err


BATCH_CASES = [
    ("speed-word", "- {procedure: p.yaml, sensor: '0083', speed: fast}\n",
     "1:46: speed: Input should be a valid number, unable to parse string as a number"),
    ("speed-zero", "- {procedure: p.yaml, sensor: '0083', speed: 0}\n", "1:46: speed: Input should be greater than or equal to 0.01"),
    ("speed-nan", "- {procedure: p.yaml, sensor: '0083', speed: .nan}\n", "1:46: speed: Input should be a finite number"),
    ("set-list", "- {procedure: p.yaml, sensor: '0083', set: [a, b]}\n", "1:44: set: Input should be a valid dictionary"),
    ("set-nested", "- {procedure: p.yaml, sensor: '0083', set: {a: [1]}}\n", "1:48: set.a.str: Input should be a valid string"),
]


@pytest.mark.parametrize(("text", "expected"), [c[1:] for c in BATCH_CASES], ids=[c[0] for c in BATCH_CASES])
def test_bad_batch_entry(text, expected, tmp_path, capsys):
    batch = tmp_path / "batch.yaml"
    batch.write_text(text, encoding="utf-8")
    rc = main(["batch", str(batch), "--sim", "--runs-dir", str(tmp_path / "runs")])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    assert f"{batch}:{expected}" in err
    assert not (tmp_path / "runs").exists()


# --------------------------------------------------------------------------------------- resume
def _run_dir(tmp_path: Path, repo: Path) -> Path:
    run = tmp_path / "runs" / "r1"
    run.mkdir(parents=True)
    (run / "rig.yaml").write_text((repo / "config" / "rig.sim.yaml").read_text(encoding="utf-8"), encoding="utf-8")
    (run / "sensors.yaml").write_text((repo / "config" / "sensors.yaml").read_text(encoding="utf-8"),
                                      encoding="utf-8")
    return run


@pytest.mark.parametrize(("content", "expected"), [
    ('{"run_id": "r1", "sensor": ', "run.json:1:28: not valid JSON: Expecting value"),
    ("[1, 2]", "run.json:1:1: run.json must be a JSON object"),
    ('{"run_id": "r1"}', "run.json:1:1: sensor: Field required"),
    ('{"run_id": "r1", "sensor": "0083", "speed": -1}', "run.json:1:1: speed: Input should be greater than 0"),
    (b"\xff\xfe{}", "run.json:1:1: not UTF-8 text: the file is damaged"),
], ids=["truncated", "not-object", "no-sensor", "bad-speed", "binary"])
def test_resume_with_a_corrupt_run_json(content, expected, tmp_path, capsys, repo):
    run = _run_dir(tmp_path, repo)
    if isinstance(content, bytes):
        (run / "run.json").write_bytes(content)
    else:
        (run / "run.json").write_text(content, encoding="utf-8")
    rc = main(["resume", str(run), "--yes"])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    assert f"{run}/{expected}" in err
    assert not (run / "journal.jsonl").exists() and not (tmp_path / "runs" / "index.sqlite").exists()


def test_resume_without_procedure_yaml(tmp_path, capsys, repo):
    run = _run_dir(tmp_path, repo)
    (run / "run.json").write_text('{"run_id": "r1", "sensor": "0083", "speed": 1000}', encoding="utf-8")
    rc = main(["resume", str(run), "--yes"])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    assert f"{run}/procedure.yaml:1:1: missing: the resolved plan of the run is needed to resume it" in err
    assert not (run / "journal.jsonl").exists() and not (tmp_path / "runs" / "index.sqlite").exists()


@pytest.mark.parametrize("command", ["resume", "show"])
def test_run_files_that_lead_out_of_the_run_or_are_fifos_are_refused(tmp_path, capsys, repo, command):
    run = _run_dir(tmp_path, repo)
    (run / "run.json").write_text('{"run_id": "r1", "sensor": "0083"}', encoding="utf-8")
    (run / "rig.yaml").rename(tmp_path / "rig.yaml")
    (run / "rig.yaml").symlink_to(tmp_path / "rig.yaml")  # a valid rig file, but not the run's own
    os.mkfifo(run / "procedure.yaml")
    rc = main([command, str(run)] + (["--yes"] if command == "resume" else []))
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    assert (f"{run}/rig.yaml:1:1: file leads out of the run directory {run} (to {tmp_path}/rig.yaml): "
            "refused") in err  # was: rig show read it (and rig resume ran on it)
    assert f"{run}/procedure.yaml:1:1: file is not a regular file (a FIFO)" in err  # was: "missing"


def test_resume_with_a_damaged_procedure_yaml_and_unknown_sensor(tmp_path, capsys, repo):
    run = _run_dir(tmp_path, repo)
    (run / "run.json").write_text('{"run_id": "r1", "sensor": "7777"}', encoding="utf-8")
    (run / "procedure.yaml").write_text(textwrap.dedent("""
        procedure: p
        source: p.yaml
        rig: r
        actions:
          - {index: one, kind: wait, source: x}
        """).lstrip(), encoding="utf-8")
    rc = main(["resume", str(run), "--yes"])
    err = capsys.readouterr().err
    assert rc == 2
    assert f"{run}/procedure.yaml:5:13: actions.0.index: Input should be a valid integer" in err
    assert "unknown sensor serial '7777'" in err
