"""The real-rig path over TCP for every tilt axis: ``rig sim`` serves the instruments on the wall clock,
``rig sim-mount`` turns its sensor as the operator would when the prompt asks, and ``rig run --rig FILE``
(the real-rig code path: socket URLs, no simulator in its process) calibrates the axis that was
mounted. Without the control channel only the axis the simulator had on the tilt axis saw the steps."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from rig.config import DEFAULT_SENSORS, load_sensors
from rig.sim_control import apply_action

REPO = Path(__file__).resolve().parent.parent
ORDER = ("imu", "table", "temperature", "multimeter")  # as config/rig.yaml lists them, /dev/ttyUSB0..3

TILT = """
procedure: tilt_over_tcp
title: a short tilt run of one axis
requires: [imu, table]
parameters:
  axis: {type: channel, default: HJY, choices: [HJX, HJY, HJZ], help: gyro axis under test}
steps:
  - prompt:
      message: "Tilt bridge, {axis} along the tilt axis: put sensor {sensor} in position 1"
      choices: [ready, abort]
      mount: {setup: tilt_lever, axis: "{axis}", position: 1}
  - table.home
  - wait: 2 s
  - segment:
      label: "tilt/{axis}/pos1"
      steps:
        - record: {duration: 3 s}
        - repeat:
            count: 3
            as: n
            steps:
              - segment:
                  label: "tilt/{axis}/pos1/step{n:02d}"
                  steps:
                    - table.step: {direction: alternate}
                    - record: {duration: 3 s}
  - analyze: {method: tilt, channel: "{axis}", segments: "tilt/{axis}/pos1", name: tilt}
"""


def _real_rig_file(tmp_path: Path, urls: dict[str, str]) -> Path:
    """config/rig.yaml (the real rig, not marked simulated) with rig sim's loopback URLs."""
    text = (REPO / "config" / "rig.yaml").read_text()
    for i, name in enumerate(ORDER):
        text = text.replace(f"url: /dev/ttyUSB{i}", f"url: {urls[name]}")
    text = text.replace("include_path: [../procedures]", f"include_path: [{REPO / 'procedures'}]")
    assert "/dev/tty" not in text and "simulated: true" not in text
    path = tmp_path / "rig.tcp.yaml"
    path.write_text(text)
    return path


def _cli(*args: str, timeout: float = 240.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "rig.cli", *args], cwd=REPO, capture_output=True, text=True,
                          timeout=timeout, env=dict(os.environ, PYTHONUNBUFFERED="1"))


class _Recorder:
    def __init__(self) -> None:
        self.calls: list[dict] = []

    def declare_setup(self, **kw) -> None:
        self.calls.append(kw)


def test_the_readme_shows_what_sim_mount_prints(capsys):
    """The README's two sim-mount examples, against a stand-in for rig sim's world: the same lines."""
    from rig.cli_sim import describe_mount

    readme = (REPO / "README.md").read_text()
    shown = re.findall(r"^# (rig sim-mount: .*)$", readme, flags=re.M)
    rig = _Recorder()
    said = [describe_mount(apply_action(rig, {"mount": {"axis": "HJX", "position": 2}})["mount"]),
            describe_mount(apply_action(rig, {"mount": {"setup": "pier", "face": "Yup", "heading_deg": 30,
                                                         "axis": "HJZ", "position": 1}})["mount"])]
    assert shown == said


def test_an_action_is_checked_like_a_procedure_mount():
    rig = _Recorder()
    assert apply_action(rig, {"mount": {"axis": "HJX", "position": 2}})["ok"]
    assert rig.calls == [{"setup": "tilt_lever", "axis": "HJX", "position": 2, "heading_deg": None,
                          "roll_deg": 0.0, "pitch_deg": 0.0}]
    bad = apply_action(rig, {"mount": {"axis": "HJX", "position": 3}})
    assert not bad["ok"] and "position" in bad["error"]
    assert not apply_action(rig, {"turn": 180})["ok"] and not apply_action(rig, [1, 2])["ok"]
    assert len(rig.calls) == 1, "a refused action must not move the sensor"


def _calibrate_over_tcp(tmp_path: Path, axis: str) -> dict:
    """Start rig sim, mount ``axis`` on its tilt axis through the control channel, run the tilt
    procedure on the real-rig path; the tilt result and the run's journal."""
    tmp_path.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "rig.cli", "sim", "--json", "--sensor", "0083"], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))
    try:
        assert proc.stdout is not None and proc.stderr is not None
        urls = json.loads(proc.stdout.readline())
        control = None
        while control is None:
            line = proc.stderr.readline()
            assert line, "rig sim ended before it printed its control channel"
            if m := re.search(r"operator actions \(rig sim-mount\) at (socket://\S+)", line):
                control = m.group(1)
        rig = _real_rig_file(tmp_path, urls)
        procedure = tmp_path / "tilt_over_tcp.yaml"
        procedure.write_text(TILT)
        # the simulator starts with HJY on the tilt axis: turn the sensor so that this axis is
        mounted = _cli("sim-mount", control, "--axis", axis, "--position", "1", timeout=30)
        assert mounted.returncode == 0, mounted.stderr
        res = _cli("run", str(procedure), "--rig", str(rig), "--sensor", "0083", "--set", f"axis={axis}", "--yes",
                   "--runs-dir", str(tmp_path / "runs"))
        assert res.returncode == 0, res.stderr[-3000:]
        run_dir = Path(res.stdout.strip().splitlines()[-1])
        journal = [json.loads(line) for line in (run_dir / "journal.jsonl").read_text().splitlines()]
        tilt = run_dir / "results" / "tilt.json"
        analysis = next(e for e in journal if e["event"] == "analysis")
        assert tilt.is_file(), f"{axis}: {analysis}"
        return {"journal": journal, "result": json.loads(tilt.read_text())}
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()


def test_every_tilt_axis_over_tcp_with_the_operator_turning_the_sensor(tmp_path):
    axes = ("HJX", "HJY", "HJZ")
    # each axis on its own rig sim, side by side: the runs wait on the wall clock, not on the CPU
    with ThreadPoolExecutor(len(axes)) as pool:
        done = dict(zip(axes, pool.map(lambda a: _calibrate_over_tcp(tmp_path / a, a), axes), strict=True))
    inventory = load_sensors(DEFAULT_SENSORS).get("0083")
    for axis, out in done.items():
        setup = next(e for e in out["journal"] if e["event"] == "setup")
        assert setup["simulated"] is False, "the run must go through the real-rig path"
        result = out["result"]
        truth = inventory.channels[axis].scale_factor
        assert result["channel"] == axis and result["n_steps"] >= 3
        # the nominal scale factor within 1 %: a gyro off the tilt axis reads no steps at all
        assert abs(result["scale_factor"] - truth) < 0.01 * truth, (axis, result["scale_factor"], truth)
