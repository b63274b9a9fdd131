"""The run directory has one owner, :class:`rig.run_dir.RunDir`: the engine writes the plan as YAML (the
record) and as JSON naming the YAML's hash; ``rig show`` and ``rig certificate`` read each file of a run
once and the plan from its JSON, never parsing the YAML (a campaign's 450 kB took ruamel seconds, several
times over); a JSON that is not the YAML's is not used; and a result's position comes from the plan."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import pytest

import rig.yaml_source as yaml_source
from rig.cli import main
from rig.run_dir import RunDir
from tests.crafted_runs import copy_run, make_base_run
from tests.engine_runs import plan_for, run


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    return make_base_run(tmp_path_factory.mktemp("base"))


@pytest.fixture
def copied(base, tmp_path) -> Path:
    return copy_run(base, tmp_path / "copy")


@pytest.fixture
def yaml_loads(monkeypatch) -> Counter:
    """Every ruamel parse from here on, by file name (the in-process cache of parsed files is emptied
    first, so a file parsed earlier by the test's set-up counts again)."""
    loads: Counter = Counter()
    real = yaml_source._load_checked

    def counting(text, name, limits, typ):
        loads[Path(name).name] += 1
        return real(text, name, limits, typ)

    monkeypatch.setattr(yaml_source, "_load_checked", counting)
    monkeypatch.setattr(yaml_source, "_parsed", {})
    return loads


@pytest.fixture
def journal_reads(monkeypatch) -> Counter:
    """Every whole read of a journal from here on, by run directory."""
    import rig.run_dir as run_dir_module

    reads: Counter = Counter()
    real = run_dir_module.read_journal

    def counting(path):
        reads[Path(path).parent.name] += 1
        return real(path)

    monkeypatch.setattr(run_dir_module, "read_journal", counting)
    return reads


def test_the_engine_writes_the_plan_as_yaml_and_as_its_json(base):
    data = json.loads((base / "plan.json").read_text())
    run = RunDir(base)
    assert data["procedure_sha256"] == run.plan_sha256()
    assert run.plan().model_dump() == run._plan_of_yaml().model_dump()


def test_rig_show_parses_no_plan_yaml_and_every_other_file_once(copied, capsys, yaml_loads):
    assert main(["show", str(copied)]) == 0, capsys.readouterr().err
    assert "procedure.yaml" not in yaml_loads
    assert yaml_loads and max(yaml_loads.values()) == 1, yaml_loads  # rig.yaml, sensors.yaml, the limits


def test_rig_certificate_parses_no_plan_yaml_reads_the_journal_once_and_each_file_once(
        copied, tmp_path, capsys, yaml_loads, journal_reads):
    assert main(["certificate", str(copied), "--out", str(tmp_path / "out")]) == 0, capsys.readouterr().err
    assert "procedure.yaml" not in yaml_loads
    assert max(yaml_loads.values()) == 1, yaml_loads
    assert journal_reads == {copied.name: 1}


def test_a_plan_json_that_is_not_of_this_procedure_yaml_is_not_used(copied, capsys):
    plan = copied / "procedure.yaml"
    plan.write_text(plan.read_text().replace("procedure: tiny_tilt", "procedure: edited_by_hand"))
    assert RunDir(copied).plan().procedure == "edited_by_hand"  # the YAML is the record
    assert main(["show", str(copied), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["plan"]["procedure"] == "edited_by_hand"
    (copied / "plan.json").write_text('{"procedure_sha256": "0", "plan": {"procedure": "forged"}}')
    assert RunDir(copied).plan().procedure == "edited_by_hand"


def test_a_run_without_plan_json_is_read_from_its_yaml_and_can_be_given_one(copied, yaml_loads):
    (copied / "plan.json").unlink()
    before = RunDir(copied).plan()
    assert yaml_loads["procedure.yaml"] == 1
    RunDir(copied).cache_plan()
    yaml_loads.clear()
    assert RunDir(copied).plan() == before and "procedure.yaml" not in yaml_loads


TWO_POSITIONS = """
    procedure: positions
    requires: [imu, table]
    steps:
      - for_each:
          var: position
          values: [2, 1]
          type: int
          steps:
            - prompt:
                message: "turn the sensor to position {position}"
                choices: [done]
                mount: {setup: tilt_lever, axis: HJY, position: "{position}"}
            - table.home
            - segment:
                label: "tilt/HJY/side{position}"
                steps:
                  - record: 20 s
                  - repeat:
                      count: 3
                      as: n
                      steps:
                        - segment:
                            label: "tilt/HJY/side{position}/step{n:02d}"
                            steps:
                              - table.step: {direction: alternate}
                              - record: 20 s
            - analyze: {method: tilt, channel: HJY, segments: "tilt/HJY/side{position}", name: "first-{position}"}
    """


def test_a_results_position_is_the_plans_mount_not_its_file_name(tmp_path):
    from rig.certificate.compose import method_results

    out = run(plan_for(tmp_path, TWO_POSITIONS), tmp_path)
    assert out.status == "completed", out.message
    found = {a.file.name: RunDir(out.run_dir).position_of(a.segments) for a in RunDir(out.run_dir).analyses()}
    assert found == {"first-2.json": 2, "first-1.json": 1}
    (axis,) = method_results([out.run_dir])[0]
    assert [p.label for p in axis.primary.positions] == ["pos1", "pos2"]  # in position order
    assert [s.rsplit("/", 1)[-1] for s in axis.primary.sources] == ["first-1.json", "first-2.json"]
