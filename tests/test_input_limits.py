"""Every bound on reading a procedure (rig/limits.py): hit, it is a located error and exit 2 in well under a
second of work; raised in the rig file's ``limits:`` block, the same procedure validates."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from rig.cli import main
from rig.config import load_rig
from rig.limits import DEFAULT_LIMITS, YAML_DEPTH_CEILING, InputLimits
from rig.procedure import load_plan
from rig.yaml_source import DiagnosticError, load_yaml

REPO = Path(__file__).resolve().parent.parent
SIM_RIG = REPO / "config" / "rig.sim.yaml"


def rig_with(tmp_path: Path, limits: str) -> Path:
    rig = tmp_path / "rig.yaml"
    rig.write_text(SIM_RIG.read_text(encoding="utf-8") + f"limits: {limits}\n", encoding="utf-8")
    return rig


def validate(capsys, path: Path, rig: Path = SIM_RIG) -> tuple[int, str]:
    t0 = time.monotonic()
    rc = main(["validate", str(path), "--rig", str(rig)])
    # a generous bound: before the limits these ran for minutes or into a MemoryError
    assert time.monotonic() - t0 < 20
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return rc, err


def test_file_size(tmp_path, capsys):
    p = tmp_path / "big.yaml"
    p.write_text("procedure: p\nsteps:\n  - wait: 1 s\n" + "# padding\n" * 50_000, encoding="utf-8")  # 500 kB
    rc, err = validate(capsys, p)
    assert rc == 2 and f"{p}:1:1: file is larger than 262144 bytes (limits.max_file_bytes)" in err
    small = tmp_path / "small.yaml"
    small.write_text("procedure: p\nsteps:\n  - wait: 1 s\n" + "# padding\n" * 10, encoding="utf-8")  # 134 bytes
    rc, err = validate(capsys, small, rig_with(tmp_path, "{max_file_bytes: 100}"))
    assert rc == 2 and "file is larger than 100 bytes" in err
    rc, err = validate(capsys, small, rig_with(tmp_path, "{max_file_bytes: 200}"))
    assert rc == 0


def test_a_special_file_is_not_read_forever(tmp_path, capsys):
    # /dev/zero has no end and /proc files report size 0: only a bounded read can refuse them
    rc, err = validate(capsys, Path("/dev/zero"))
    assert rc == 2 and "/dev/zero:1:1: not a regular file" in err


def test_billion_laughs(tmp_path, capsys):
    lines = ["procedure: p", 'a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for i in range(1, 9):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    lines.append("steps: [*a8]")
    p = tmp_path / "lol.yaml"
    p.write_text("\n".join(lines) + "\n", encoding="utf-8")
    rc, err = validate(capsys, p)
    assert rc == 2 and "values after expanding aliases (limits.max_yaml_nodes)" in err


def test_alias_count(tmp_path, capsys):
    p = tmp_path / "aliases.yaml"
    p.write_text("procedure: p\nsteps:\n  - wait: &d 1 s\n" + "  - wait: *d\n" * 101, encoding="utf-8")
    rc, err = validate(capsys, p)
    assert rc == 2 and f"{p}:104:11: more than 100 '*alias' references (limits.max_yaml_aliases)" in err
    rc, _ = validate(capsys, p, rig_with(tmp_path, "{max_yaml_aliases: 200}"))
    assert rc == 0


def test_nesting_depth_is_refused_before_building(tmp_path, capsys):
    p = tmp_path / "deep.yaml"
    p.write_text("procedure: p\nsteps: " + "[" * 100_000 + "]" * 100_000 + "\n", encoding="utf-8")
    rc, err = validate(capsys, p)
    assert rc == 2 and f"{p}:2:71: nested more than 64 levels deep (limits.max_yaml_depth)" in err


def test_depth_ceiling_can_be_used_without_recursion_error(tmp_path):
    # the largest depth the rig file may allow must itself be safe to build and validate
    p = tmp_path / "deep.yaml"
    depth = YAML_DEPTH_CEILING
    p.write_text("procedure: p\nsteps:\n  - wait: " + "[" * (depth - 3) + "]" * (depth - 3) + "\n", encoding="utf-8")
    rig = load_rig(rig_with(tmp_path, f"{{max_yaml_depth: {depth}}}"))
    with pytest.raises(DiagnosticError) as exc:
        load_plan(p, rig)
    assert "duration" in str(exc.value)  # an ordinary validation error, not a RecursionError


def test_repeat_count_and_override(tmp_path, capsys):
    p = tmp_path / "rep.yaml"
    p.write_text("procedure: p\nsteps:\n  - repeat: {count: 6, steps: [wait: 1 s]}\n", encoding="utf-8")
    rc, err = validate(capsys, p, rig_with(tmp_path, "{max_repeat_count: 5}"))
    assert rc == 2 and f"{p}:3:21: repeat count 6 is above 5 (limits.max_repeat_count in the rig file)" in err
    rc, _ = validate(capsys, p, rig_with(tmp_path, "{max_repeat_count: 6}"))
    assert rc == 0


def test_plan_size_from_nested_repeats(tmp_path, capsys):
    p = tmp_path / "nested.yaml"
    p.write_text("procedure: p\nsteps:\n  - repeat:\n      count: 10000\n      steps:\n"
                 "        - repeat: {count: 10000, steps: []}\n", encoding="utf-8")
    rc, err = validate(capsys, p)
    assert rc == 2
    assert "plan too large: more than 100000 steps after unrolling repeat, for_each and include" in err


def test_include_chain_depth(tmp_path, capsys):
    for i in range(40):
        (tmp_path / f"c{i}.yaml").write_text(f"procedure: c{i}\nsteps:\n  - include: c{i + 1}.yaml\n", encoding="utf-8")
    (tmp_path / "c40.yaml").write_text("procedure: c40\nsteps:\n  - wait: 1 s\n", encoding="utf-8")
    rc, err = validate(capsys, tmp_path / "c0.yaml")
    assert rc == 2
    errors = [line for line in err.splitlines() if "include chain" in line]
    assert len(errors) == 1 and errors[0].endswith("c15.yaml:3:14: include chain longer than 16 files "
                                                   "(limits.max_include_depth in the rig file)")
    rc, _ = validate(capsys, tmp_path / "c0.yaml", rig_with(tmp_path, "{max_include_depth: 41}"))
    assert rc == 0


def test_include_chain_deeper_than_the_stack(tmp_path, capsys):
    # with the include limit lifted far, the Python stack is the bound: an error, not a RecursionError
    for i in range(400):
        (tmp_path / f"c{i}.yaml").write_text(
            f"procedure: c{i}\nsteps:\n  - segment: {{label: a, steps: [include: c{i + 1}.yaml]}}\n", encoding="utf-8")
    (tmp_path / "c400.yaml").write_text("procedure: c400\nsteps:\n  - wait: 1 s\n", encoding="utf-8")
    rc, err = validate(capsys, tmp_path / "c0.yaml", rig_with(tmp_path, "{max_include_depth: 1000}"))
    assert rc == 2
    assert f"{tmp_path / 'c0.yaml'}:1:1: the procedure nests too deeply to resolve" in err


def test_include_diamond(tmp_path, capsys):
    # each level includes the next twice: 2^30 files to read without a bound
    for i in range(30):
        (tmp_path / f"d{i}.yaml").write_text(
            f"procedure: d{i}\nsteps:\n  - include: d{i + 1}.yaml\n  - include: d{i + 1}.yaml\n", encoding="utf-8")
    (tmp_path / "d30.yaml").write_text("procedure: d30\nsteps:\n  - wait: 1 s\n", encoding="utf-8")
    rc, err = validate(capsys, tmp_path / "d0.yaml")
    assert rc == 2 and "include chain longer than 16 files" in err
    rc, err = validate(capsys, tmp_path / "d0.yaml", rig_with(tmp_path, "{max_include_depth: 40}"))
    assert rc == 2 and "more than 500 includes in one plan (limits.max_includes in the rig file)" in err


def test_include_fan_out(tmp_path, capsys):
    (tmp_path / "leaf.yaml").write_text("procedure: leaf\nsteps:\n  - wait: 1 s\n", encoding="utf-8")
    p = tmp_path / "wide.yaml"
    p.write_text("procedure: wide\nsteps:\n" + "  - include: leaf.yaml\n" * 501, encoding="utf-8")
    rc, err = validate(capsys, p)
    assert rc == 2 and f"{p}:503:14: more than 500 includes in one plan" in err
    rc, _ = validate(capsys, p, rig_with(tmp_path, "{max_includes: 501}"))
    assert rc == 0


def test_label_width_override(tmp_path, capsys):
    p = tmp_path / "w.yaml"
    p.write_text('procedure: p\nparameters:\n  s: {type: str, default: a}\nrequires: [imu]\nsteps:\n'
                 '  - record: {duration: 1 s, label: "x{s:>90}"}\n', encoding="utf-8")
    rc, _ = validate(capsys, p)
    assert rc == 0
    rc, err = validate(capsys, p, rig_with(tmp_path, "{max_label_width: 50}"))
    assert rc == 2 and "width 90 in '>90' is above 50 (limits.max_label_width)" in err
    # a wider label passes the width limit it is given but not the rule for names that become paths
    p.write_text('procedure: p\nparameters:\n  s: {type: str, default: a}\nrequires: [imu]\nsteps:\n'
                 '  - record: {duration: 1 s, label: "x{s:>300}"}\n', encoding="utf-8")
    rc, err = validate(capsys, p, rig_with(tmp_path, "{max_label_width: 300}"))
    assert rc == 2 and "is 301 characters long, more than 100" in err


def test_the_real_procedures_are_far_inside_the_limits():
    rig = load_rig(SIM_RIG)
    # the whole campaign at the paper's numbers (campaign.yaml: 1385 plan steps; temperature_sweep.yaml,
    # the longest file, 3.5 kB) stays more than 50 times inside the defaults
    for path in sorted((REPO / "procedures").glob("*.yaml")):
        assert path.stat().st_size < DEFAULT_LIMITS.max_file_bytes / 50
        assert len(load_plan(path, rig).actions) < DEFAULT_LIMITS.max_plan_steps / 50


def test_tight_limits_reach_the_loader(tmp_path):
    p = tmp_path / "p.yaml"
    p.write_text("procedure: p\nsteps: [[[1]]]\n", encoding="utf-8")
    # the top mapping is level 1, the three lists levels 2 to 4
    with pytest.raises(DiagnosticError, match="nested more than 3 levels deep"):
        load_yaml(p, limits=InputLimits(max_yaml_depth=3))
    assert load_yaml(p, limits=InputLimits(max_yaml_depth=4)).data["steps"] == [[[1]]]
