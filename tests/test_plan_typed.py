"""Typed plans: arguments are models, a labelled record is one action, and the planner's expected
state after each action is what resume restores."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

from ruamel.yaml import YAML

from drivers.virtual_time import run_virtual
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG, load_rig_doc, load_sensors
from rig.engine.operator import ScriptedOperator
from rig.engine.resume import expected_states
from rig.kinds.step_table import PlannedStep, TableState
from rig.kinds.temperature_controller import ControllerState, PlannedWaitStable
from rig.procedure import load_plan
from rig.procedure.plan import Plan, PromptArgs, RecordArgs
from rig.sessions import resume_run, start_run
from tests.engine_runs import journal_dicts

PROC = """
    procedure: typed
    requires: [imu, table, temperature, multimeter]
    steps:
      - table.home
      - table.step: {direction: up}
      - table.step: {direction: up}
      - record: {duration: 10 s, label: tilt/HJY/pos1/step01}
      - temperature.set: {setpoint: 25 degC}
      - temperature.wait_stable: {tolerance: 1 K, hold: 1 min}
      - prompt: {message: "go on?", choices: [continue, abort]}
      - record: 5 s
    """


def _plan(tmp_path: Path, text: str = PROC) -> Plan:
    p = tmp_path / "proc.yaml"
    p.write_text(textwrap.dedent(text).lstrip())
    cfg, doc = load_rig_doc(DEFAULT_SIM_RIG)
    return load_plan(p, cfg, rig_doc=doc, sensor=load_sensors(DEFAULT_SENSORS).get("0083"))


def _yaml_round_trip(plan: Plan, tmp_path: Path) -> Plan:
    # the way a run directory keeps it (session._dump_yaml) and resume reads it back
    path = tmp_path / "procedure.yaml"
    y = YAML(typ="safe")
    y.default_flow_style = False
    with open(path, "w", encoding="utf-8") as fh:
        y.dump(json.loads(plan.model_dump_json()), fh)
    with open(path, encoding="utf-8") as fh:
        return Plan.model_validate(YAML(typ="safe").load(fh))


def test_actions_carry_typed_arguments_and_expected_states_through_the_run_directory(tmp_path):
    plan = _plan(tmp_path)
    again = _yaml_round_trip(plan, tmp_path)
    assert again == plan
    step = again.actions[2]
    assert isinstance(step.args, PlannedStep) and step.args.target == 0.002 and step.args.direction == "up"
    assert step.state == TableState(position=0.002, homed=True, moved=True)
    soak = next(a for a in again.actions if a.kind == "temperature.wait_stable")
    assert isinstance(soak.args, PlannedWaitStable) and soak.args.setpoint == 25.0
    assert soak.state == ControllerState(setpoint=25.0, chamber=25.0)
    assert isinstance(next(a for a in again.actions if a.kind == "prompt").args, PromptArgs)


def test_a_labelled_record_is_one_action_shown_as_its_three_steps(tmp_path):
    plan = _plan(tmp_path)
    records = [a for a in plan.actions if a.kind == "record"]
    assert [a.label for a in records] == ["tilt/HJY/pos1/step01", None]
    assert not any(a.kind.startswith("segment_") for a in plan.actions)
    labelled = records[0]
    assert isinstance(labelled.args, RecordArgs) and labelled.rows == 3
    assert labelled.segments == []  # it opens its own segment
    after = plan.actions[plan.actions.index(labelled) + 1]
    assert after.index == labelled.index + 3  # numbered as rig validate shows it
    text = plan.render()
    assert f"{labelled.index:>5}  segment_start" in text and f"{labelled.index + 2:>5}  segment_end" in text
    assert f"Total: {plan.last_index} steps" in text and plan.last_index == len(plan.actions) + 2


def test_a_plan_written_with_three_actions_per_labelled_record_still_loads_as_one(tmp_path):
    old = {"procedure": "p", "source": "p.yaml", "rig": "r", "actions": [
        {"index": 1, "kind": "table.step", "instrument": "table", "source": "p:1:1",
         "args": {"direction": "up", "height": 0.001, "settle": 2.0, "target": 0.001}},
        {"index": 2, "kind": "segment_start", "args": {"label": "L"}, "source": "p:2:1"},
        {"index": 3, "kind": "record", "args": {"duration": 10.0, "label": "L"}, "duration": 10.0, "source": "p:2:1"},
        {"index": 4, "kind": "segment_end", "args": {"label": "L"}, "source": "p:2:1"},
        {"index": 5, "kind": "wait", "args": {"duration": 1.0}, "duration": 1.0, "source": "p:3:1"},
        {"index": 6, "kind": "temperature.set", "instrument": "temperature", "args": {"setpoint": 30.0},
         "source": "p:4:1"},
        {"index": 7, "kind": "temperature.off", "instrument": "temperature", "source": "p:5:1"},
        {"index": 8, "kind": "temperature.set", "instrument": "temperature", "args": {"setpoint": 40.0},
         "source": "p:6:1"},
    ]}
    plan = Plan.model_validate(old)
    assert [(a.index, a.kind) for a in plan.actions][:3] == [(1, "table.step"), (2, "record"), (5, "wait")]
    assert isinstance(plan.actions[0].args, PlannedStep) and plan.actions[0].instrument_kind == "step_table"
    assert plan.last_index == 8
    # such a plan kept no states: its arguments give them, so resuming it still restores the rig
    assert expected_states([a for a in plan.actions if a.index <= 7]) == {
        "table": TableState(position=0.001, moved=True), "temperature": ControllerState(setpoint=None, chamber=15.0)}
    assert expected_states(plan.actions)["temperature"].setpoint == 40.0


def test_a_labelled_record_stamps_its_own_segment(tmp_path):
    plan = _plan(tmp_path, """
        procedure: seg
        requires: [imu]
        steps:
          - record: {duration: 30 s, label: noise/a}
        """)
    out = run_virtual(start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS, sensor_serial="0083",
                                runs_dir=tmp_path / "runs", operator=ScriptedOperator(), unattended=True))
    assert out.status == "completed", out.message
    events = list(journal_dicts(out.run_dir))
    start = next(e for e in events if e["event"] == "segment_start")
    end = next(e for e in events if e["event"] == "segment_end")
    assert start["label"] == end["label"] == "noise/a" and end["ts"] - start["ts"] == 30.0
    assert [e["index"] for e in events if e["event"] == "action_end"] == [1]


def test_resume_restores_the_state_the_plan_recorded(tmp_path):
    plan = _plan(tmp_path, """
        procedure: resume_state
        requires: [imu, table, temperature]
        steps:
          - table.home
          - table.step: {direction: up}
          - temperature.set: {setpoint: 22 degC}
          - prompt: {message: "stop here?", choices: [abort, continue]}
          - record: 5 s
        """)
    out = run_virtual(start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS, sensor_serial="0083",
                                runs_dir=tmp_path / "runs", operator=ScriptedOperator(), unattended=True))
    assert out.status == "aborted"  # the operator's first choice: abort, after step 3
    # the expected state is data of the plan: resume restores what it says, it does not work it out again
    path = out.run_dir / "procedure.yaml"
    data = YAML(typ="safe").load(path.read_text())
    data["actions"][1]["state"]["position"] = 0.005
    data["actions"][2]["state"]["setpoint"] = 21.0
    y = YAML(typ="safe")
    y.default_flow_style = False
    with open(path, "w", encoding="utf-8") as fh:
        y.dump(data, fh)
    outcome = run_virtual(resume_run(out.run_dir, operator=ScriptedOperator(["continue"]), unattended=True))
    assert outcome.status == "completed", outcome.message
    events = list(journal_dicts(out.run_dir))
    after = events[next(i for i, e in enumerate(events) if e["event"] == "resume"):]
    restore = next(e for e in after if e["event"] == "restore")
    assert restore["table_target"] == 0.005 and restore["setpoint"] == 21.0
    commands = [(e["instrument"], e["method"], e["args"]) for e in after if e["event"] == "command"]
    assert ("table", "move_absolute", [5000]) in commands
    assert ("temperature", "set_setpoint", [21.0]) in commands
