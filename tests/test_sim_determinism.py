"""The simulated rig on virtual time repeats to the bit: same plan, sensor, seed and start give the same
samples, journal and results, on an idle machine or beside CPU-burning processes."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import obspy

from drivers.base import CHANNELS
from drivers.virtual_time import run_virtual
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG, load_rig_doc, load_sensors
from rig.engine.operator import ScriptedOperator
from rig.engine.session import RunOutcome
from rig.procedure import load_plan
from rig.sessions import start_run

PLAN = """
    procedure: determinism
    requires: [imu, table, temperature, multimeter]
    steps:
      - prompt: {message: mount, choices: [ready, abort], mount: {setup: tilt_lever, axis: HJY, position: 1}}
      - table.home
      - segment:
          label: tilt/HJY/pos1
          steps:
            - record: 20 s
            - repeat:
                count: 4
                as: n
                steps:
                  - segment:
                      label: "tilt/HJY/pos1/step{n:02d}"
                      steps:
                        - table.step: {direction: alternate}
                        - record: 20 s
      - temperature.set: {setpoint: 25 degC}
      - temperature.wait_stable: {tolerance: 1 K, hold: 2 min, timeout: 4 h}
      - record: {duration: 10 min, label: noise/25C}
      - temperature.off
      - analyze: {method: tilt, channel: HJY, segments: "tilt/HJY/pos1"}
      - analyze: {method: allan, segments: "noise/25C"}
    """
START = 1_797_000_000.0  # a fixed simulated start: the run's dates and ids repeat too


def _run(tmp_path: Path, name: str) -> RunOutcome:
    proc = tmp_path / "proc.yaml"
    proc.write_text(textwrap.dedent(PLAN).lstrip())
    cfg, doc = load_rig_doc(DEFAULT_SIM_RIG)
    plan = load_plan(proc, cfg, rig_doc=doc, sensor=load_sensors(DEFAULT_SENSORS).get("0083"))
    return run_virtual(start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS,
                                 sensor_serial="0083", runs_dir=tmp_path / name, operator=ScriptedOperator(),
                                 unattended=True, seed=7, start_time=START))


@contextmanager
def cpu_burners(n: int = 2) -> Iterator[None]:
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]
    try:
        yield
    finally:
        for p in procs:
            p.kill()
            p.wait()


def _samples(run_dir: Path) -> dict[str, tuple[float, np.ndarray]]:
    out = {}
    for cha in CHANNELS:
        st = obspy.Stream()
        for f in sorted((run_dir / "data").rglob(f"*.{cha}.D.*")):
            st += obspy.read(str(f))
        st.merge()
        assert len(st) == 1, f"{cha}: {st}"
        out[cha] = (st[0].stats.starttime.timestamp, st[0].data)
    return out


def _journal(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "journal.jsonl").read_text().splitlines()]


def _results(run_dir: Path) -> dict[str, dict]:
    return {p.name: json.loads(p.read_text()) for p in sorted((run_dir / "results").glob("*.json"))}


def test_same_seed_same_samples_journal_and_results_under_load(tmp_path):
    idle = _run(tmp_path, "idle")
    with cpu_burners(2):
        loaded = _run(tmp_path, "loaded")
    assert idle.status == loaded.status == "completed", (idle.message, loaded.message)
    assert idle.run_id == loaded.run_id

    a, b = _samples(idle.run_dir), _samples(loaded.run_dir)
    for cha in CHANNELS:
        assert a[cha][0] == b[cha][0], f"{cha}: start {a[cha][0]} vs {b[cha][0]}"
        assert np.array_equal(a[cha][1], b[cha][1]), f"{cha}: samples differ"
    assert len(a["HJY"][1]) > 60_000  # the whole run was recorded (about 20 minutes and more)

    ja, jb = _journal(idle.run_dir), _journal(loaded.run_dir)
    assert [e["event"] for e in ja] == [e["event"] for e in jb]
    assert ja == jb  # every timestamp and reading too: no wall-clock field in the journal
    ra, rb = _results(idle.run_dir), _results(loaded.run_dir)
    assert set(ra) == {"tilt-HJY-tilt_HJY_pos1.json", *(k for k in ra if k.startswith("allan"))}
    assert ra == rb


def test_another_seed_gives_other_noise(tmp_path):
    """The seed reaches the sensor noise (it did not, before virtual time: the IMU ignored it)."""
    proc = tmp_path / "proc.yaml"
    proc.write_text("procedure: quiet\nrequires: [imu]\nsteps:\n  - record: 30 s\n")
    cfg, doc = load_rig_doc(DEFAULT_SIM_RIG)
    plan = load_plan(proc, cfg, rig_doc=doc, sensor=load_sensors(DEFAULT_SENSORS).get("0083"))
    runs = [run_virtual(start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS,
                                  sensor_serial="0083", runs_dir=tmp_path / f"s{seed}", operator=ScriptedOperator(),
                                  unattended=True, seed=seed, start_time=START)) for seed in (1, 2)]
    one, two = (_samples(r.run_dir)["HJX"][1] for r in runs)
    n = min(len(one), len(two))
    assert n > 2000 and not np.array_equal(one[:n], two[:n])
