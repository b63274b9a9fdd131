"""Every procedure in procedures/ validates and runs end to end on the simulated rig (shortened by
overrides), the campaign ends in a certificate, and every run ends with a summary."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest

from drivers.virtual_time import run_virtual
from rig.cli import main
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG, REPO_ROOT, load_rig_doc, load_sensors
from rig.engine.operator import ScriptedOperator
from rig.engine.progress import ProgressPrinter
from rig.procedure import load_plan
from rig.procedure.resolver import parse_overrides
from rig.run_summary import summary_lines
from rig.sessions import start_run

PROCEDURES = sorted(p.name for p in (REPO_ROOT / "procedures").glob("*.yaml"))

# the overrides that make each procedure short; the numbers of positions and axes stay the paper's
SHORT: dict[str, list[str]] = {
    "fog_tilt_table.yaml": ["steps=3", "dwell=12 s"],
    "accel_step_table.yaml": ["steps=3"],
    "earth_reference.yaml": ["duration=15 min"],
    "earth_multiposition.yaml": ["duration=5 min"],
    "multiposition.yaml": ["duration=5 min"],
    "self_noise.yaml": ["duration=10 min"],
    "heat_soak.yaml": ["temperature=25 degC", "soak=5 min", "tolerance=1 K"],
    "temperature_sweep.yaml": ["temperatures=30 degC", "soak=10 min", "noise=10 min", "steps=3", "tolerance=1 K"],
    "demo.yaml": ["steps=3", "soak=5 min", "noise=10 min"],
    "certificate_campaign.yaml": ["steps=3", "earth=15 min", "noise=10 min"],
    "campaign.yaml": ["noise=5 min", "tilt_steps=3", "accel_steps=3", "earth=10 min", "temperatures=20 degC",
                      "soak=5 min", "sweep_noise=5 min", "faces=5 min"],
}


def _run(name: str, tmp_path: Path, observers: list | None = None):
    rig, doc = load_rig_doc(DEFAULT_SIM_RIG)
    plan = load_plan(REPO_ROOT / "procedures" / name, rig, rig_doc=doc,
                     sensor=load_sensors(DEFAULT_SENSORS).get("0083"), overrides=parse_overrides(SHORT[name]))
    return run_virtual(start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS, sensor_serial="0083",
                                 runs_dir=tmp_path / "runs", operator=ScriptedOperator(), unattended=True,
                                 observers=observers or []))


def _analyses(run_dir: Path) -> list[dict]:
    lines = (run_dir / "journal.jsonl").read_text().splitlines()
    return [e for e in map(json.loads, lines) if e.get("event") == "analysis"]


def test_every_procedure_has_a_short_form_here():
    assert sorted(SHORT) == PROCEDURES


@pytest.mark.parametrize("name", PROCEDURES)
def test_procedure_validates_with_its_defaults(name, capsys):
    rc = main(["validate", f"procedures/{name}", "--rig", "config/rig.sim.yaml", "--sensor", "0083"])
    out = capsys.readouterr().out
    assert rc == 0 and "ETA" in out


# campaign.yaml: below, with its certificate; certificate_campaign.yaml: end to end in test_certificate.py
@pytest.mark.parametrize("name", [n for n in PROCEDURES if n not in ("campaign.yaml", "certificate_campaign.yaml")])
def test_procedure_runs_end_to_end(name, tmp_path):
    out = _run(name, tmp_path)
    assert out.status == "completed", out.message
    bad = [(e["method"], e.get("message")) for e in _analyses(out.run_dir) if e["status"] != "ok"]
    assert not bad


def test_accel_step_table_calibrates_hnx_and_hnz_in_two_positions(tmp_path):
    out = _run("accel_step_table.yaml", tmp_path)
    results = sorted(p.name for p in (out.run_dir / "results").glob("step-*.json"))
    assert results == [f"step-{c}-step_{c}_pos{p}.json" for c in ("HNX", "HNZ") for p in (1, 2)]
    truth = {"HNX": 411917.0, "HNZ": 413184.0}  # Table 4, sensor 0083: the simulator's truth
    for name in results:
        r = json.loads((out.run_dir / "results" / name).read_text())
        assert r["n_steps"] == 3
        assert abs(r["scale_factor"] / truth[r["channel"]] - 1) < 0.1  # a manual step table scatters


@pytest.mark.campaign
def test_campaign_ends_in_a_certificate_and_a_summary(tmp_path, capsys):
    log = io.StringIO()
    # the log make demo writes (no terminal), its wall-clock heartbeat left out: the lines the plan's
    # structure earns (tenths, prompts, procedures, segment groups) leave room for a few heartbeats
    out = _run("campaign.yaml", tmp_path, observers=[ProgressPrinter(log, live=False, now=lambda: 0.0)])
    assert out.status == "completed", out.message
    progress = log.getvalue().splitlines()
    assert 30 <= len(progress) <= 70, "\n".join(progress)
    cert = next(e for e in _analyses(out.run_dir) if e["method"] == "certificate")
    assert cert["status"] == "ok"
    data = json.loads((out.run_dir / cert["result"]["files"]["json"]).read_text())
    channels = {r["channel"]: r for r in data["results"]}
    # all six axes: HNY from the six faces, where no table reaches it
    assert {"HJX", "HJY", "HJZ", "HNX", "HNY", "HNZ"} == set(channels)
    assert channels["HNY"]["primary"]["method"] == "multi-position (gravity)"
    assert channels["HNX"]["secondary"]["method"] == "multi-position (gravity)"
    beyond = data["beyond"]
    assert {b["channel"] for b in beyond["biases"]} == {"HJX", "HJY", "HJZ"}
    assert {b["channel"] for b in beyond["accelerometer_biases"]} == {"HNX", "HNY", "HNZ"}
    assert any(m["method"].startswith("gravity, multi-position") for m in beyond["matrices"])
    # and from the tilt and step runs: both triads' matrices, HNX and HNY from the tilt steps
    assert {m["triad"] for m in beyond["matrices"]} == {"gyro", "accelerometer"} and len(beyond["matrices"]) == 3
    assert {a["channel"] for a in beyond["horizontal_accelerometers"]} == {"HNX", "HNY"}
    # the sweep's HJY tilt steps (bridge on the table, hot) are not pooled into the basement calibration
    assert channels["HJY"]["primary"]["n"] == 6 and channels["HNX"]["primary"]["n"] == 6
    assert all(v["short_tau_noise"] for v in data["noise"]["values"])
    lines, pdf = summary_lines(out.run_dir)
    text = "\n".join(lines)
    assert pdf is not None and pdf.is_file() and pdf.suffix == ".pdf"
    assert "completed" in lines[0] and "interlock trips: 0" in text and "operator deviations: 0" in text
    hjx = next(ln for ln in lines if "tilt-HJX-tilt_HJX_pos1" in ln)
    assert " ± " in hjx and hjx.rstrip().endswith(("PASS", "MARGINAL", "FAIL"))
    assert "certificate" in text and "PASS" in text
