"""Helpers the engine tests share: a plan from procedure text, and a run of it on the simulated rig."""

from __future__ import annotations

import asyncio
import textwrap

from drivers.virtual_time import run_virtual
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG, load_rig_doc, load_sensors
from rig.engine.operator import ScriptedOperator
from rig.procedure import load_plan
from rig.sessions import start_run


def plan_for(tmp_path, text, rig=DEFAULT_SIM_RIG, sensor="0083"):
    p = tmp_path / "proc.yaml"
    p.write_text(textwrap.dedent(text).lstrip())
    cfg, doc = load_rig_doc(rig)
    return load_plan(p, cfg, rig_doc=doc, sensor=load_sensors(DEFAULT_SENSORS).get(sensor))


def run(plan, tmp_path, rig=DEFAULT_SIM_RIG, **kw):
    return run_virtual(start_run(plan, rig_path=rig, sensors_path=DEFAULT_SENSORS, sensor_serial="0083",
                                 runs_dir=tmp_path / "runs", operator=ScriptedOperator(),
                                 unattended=True, **kw))


def go(plan, rig, tmp_path, hook):
    """Run ``plan`` unattended with ``hook(engine)`` started as a task once the engine exists."""
    def on_engine(engine):
        asyncio.get_running_loop().create_task(hook(engine))

    return run(plan, tmp_path, rig=rig, on_engine=on_engine)


def journal_dicts(run_dir) -> list[dict]:
    """A run's journal events (read through their models) as plain dicts, for subset checks."""
    from rig.engine.journal import read_journal

    return [e.model_dump() for e in read_journal(run_dir)]
