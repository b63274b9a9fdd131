"""``rig monitor`` on a simulated deployment (``rig sim-deploy``): every injected fault is flagged on its
day(s) with its reason, the healthy days raise no flag, the JSON schema is stable, the exit codes, and
the Dask path (a cluster the test starts, given by its address) gives the serial path's results.

Eight days at 5 Hz (the quantisation of the FOG's counts stays below its self-noise from about 5 Hz
up) and 4 h PSD windows keep it to seconds of compute."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from drivers.sim.deployment import default_faults
from rig.cli import main
from rig.config import REPO_ROOT
from rig.monitor.model import SCHEMA_VERSION, StationDay

DAYS = 8
DATES = [f"2026-03-{d:02d}" for d in range(1, DAYS + 1)]


@pytest.fixture(scope="module")
def deployment(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("deploy")
    assert main(["sim-deploy", str(out), "--days", str(DAYS), "--sample-rate", "5"]) == 0
    (out / "limits.yaml").write_text("model: IMU50\npsd_window: 4 h\n", encoding="utf-8")
    return out


def _args(dep: Path, out: Path, *extra: str) -> list[str]:
    return ["monitor", str(dep / "archive"), "--inventory", str(dep / "certificate-0083.xml"),
            "--limits", str(dep / "limits.yaml"), "--out", str(out), *extra]


def _days(out: Path) -> dict[str, StationDay]:
    days = [StationDay.model_validate_json(p.read_text()) for p in sorted(out.glob("XX.I0083/*.????-??-??.json"))]
    return {d.day: d for d in days}


@pytest.fixture(scope="module")
def serial(deployment, tmp_path_factory) -> tuple[int, dict[str, StationDay], Path]:
    out = tmp_path_factory.mktemp("serial")
    status = main(_args(deployment, out, "--serial"))
    return status, _days(out), out


def test_each_injected_fault_is_flagged_on_its_days_with_its_reason_and_no_other_day(serial):
    status, days, _ = serial
    assert status == 1
    assert sorted(days) == DATES
    expected: dict[str, set[tuple[str, str]]] = {d: set() for d in DATES}
    for f in default_faults(DAYS):
        for k in range(f.first, f.last + 1):
            expected[DATES[k]] |= {
                "bias_step": {("HNX", "hourly_step")},
                "scale_factor": {("HJZ", "earth_rate")},
                "noisy": {("HJY", "psd")},
                "gap": {(c, m) for c in ("HJX", "HJY", "HJZ", "HNX", "HNY", "HNZ") for m in ("gaps", "availability")},
                "clock": {(c, m) for c in ("HJX", "HJY", "HJZ", "HNX", "HNY", "HNZ")
                          for m in ("timing_quality", "overlaps", "gaps")},
            }[f.kind]
    found = {d: {(f.channel, f.metric) for f in days[d].flags} for d in DATES}
    assert found == expected
    clean = [d for d in DATES if not expected[d]]
    assert clean == ["2026-03-01", "2026-03-08"]  # no false alarm over the healthy days
    reasons = {f.metric: f.reason for d in DATES for f in days[d].flags}
    assert reasons["earth_rate"].startswith("HJZ apparent earth rate 0.5")
    assert "% above the certificate, beyond U" in reasons["earth_rate"]
    assert "HNX bias step of" in reasons["hourly_step"]
    assert "dB above the certificate's self-noise" in reasons["psd"]
    assert "timing quality 10 % (blockette 1001)" in reasons["timing_quality"]
    assert "the time jumped back" in reasons["overlaps"]


def test_the_healthy_days_agree_with_the_certificate_within_U(serial):
    _, days, _ = serial
    for d in ("2026-03-01", "2026-03-08"):
        ref = {c.channel: c.reference for c in days[d].channels if c.reference is not None}
        assert set(ref) == {"HJZ", "HNZ"}
        for r in ref.values():
            assert abs(r.relative_deviation) < r.tolerance / 2
        for c in days[d].channels:
            assert c.coverage.availability == 1.0 and c.timing_quality_min == 100
            assert c.psd_excess_db is not None and abs(c.psd_excess_db) < 3.0


def test_a_span_of_healthy_days_exits_0(deployment, tmp_path):
    assert main(_args(deployment, tmp_path, "--serial", "--no-report", "--start", "2026-03-08",
                      "--end", "2026-03-08")) == 0
    assert sorted(p.name for p in tmp_path.glob("*/*.json")) == ["XX.I0083.00.2026-03-08.json",
                                                                  "XX.I0083.00.summary.json"]


def test_the_json_schema_is_stable(serial):
    _, days, out = serial
    doc = json.loads(next(out.glob("XX.I0083/*.2026-03-01.json")).read_text())
    assert doc["schema_version"] == SCHEMA_VERSION == 1
    assert list(doc) == ["schema_version", "network", "station", "location", "day", "certificate", "inventory",
                         "channels", "flags", "seconds"]
    assert list(doc["channels"][2]) == ["channel", "units", "sensitivity", "coverage", "timing_quality_mean",
                                        "timing_quality_min", "dc_offset", "rms", "hourly_step", "psd",
                                        "self_noise_db", "psd_excess_db", "reference"]
    assert list(doc["channels"][2]["reference"]) == ["quantity", "input", "bias_counts", "apparent_scale_factor",
                                                     "relative_deviation", "tolerance", "quiet"]
    flagged = json.loads(next(out.glob("XX.I0083/*.2026-03-03.json")).read_text())
    assert list(flagged["flags"][0]) == ["channel", "metric", "value", "limit", "reason"]
    summary = json.loads(next(out.glob("XX.I0083/*.summary.json")).read_text())
    assert summary["flagged_days"] == DATES[1:-1]


def test_the_report_lists_the_flagged_days_with_their_reasons_and_the_plots(serial):
    from pypdf import PdfReader

    pdf = PdfReader(next(serial[2].glob("XX.I0083/*.report.pdf")))
    text = " ".join(p.extract_text() for p in pdf.pages)
    assert "Days flagged 6 of 8" in text
    assert "HJZ apparent earth rate 0.50 % above the certificate" in text
    assert "all channels 1 gap(s), 3.00 h in all" in text
    assert len(pdf.pages) >= 2  # the six figures follow the tables


def test_the_dask_path_on_a_cluster_given_by_its_address_gives_the_serial_results(deployment, serial, tmp_path):
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        status = main(_args(deployment, tmp_path, "--scheduler", cluster.scheduler_address,
                            "--no-report", "--start", "2026-03-02", "--end", "2026-03-03"))
    assert status == 1
    got = _days(tmp_path)
    assert sorted(got) == ["2026-03-02", "2026-03-03"]
    for d, day in got.items():
        assert day.model_dump(exclude={"seconds"}) == serial[1][d].model_dump(exclude={"seconds"})


@pytest.mark.parametrize("case", ["no inventory", "no certificate", "no archive", "bad date"])
def test_input_errors_exit_2_naming_the_file(deployment, tmp_path, capsys, case):
    args = _args(deployment, tmp_path, "--serial", "--no-report")
    if case == "no inventory":
        args[3] = str(tmp_path / "missing.xml")
    elif case == "no certificate":
        xml = tmp_path / "alone.xml"
        xml.write_bytes((deployment / "certificate-0083.xml").read_bytes())
        args[3] = str(xml)
    elif case == "no archive":
        args[1] = str(tmp_path / "nowhere")
    else:
        args += ["--start", "2026-13-01"]
        with pytest.raises(SystemExit) as exc:
            main(args)
        assert exc.value.code == 2
        return
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("rig monitor: error: ")
    named = {"no inventory": "missing.xml", "no certificate": "alone.json", "no archive": "nowhere"}[case]
    assert named in err


def test_the_monitor_command_does_not_import_dask_at_start_up():
    code = ("import sys, rig.cli, rig.cli_monitor\nrig.cli.build_parser()\n"
            "print(sorted(m for m in ('dask', 'distributed', 'obspy', 'numpy') if m in sys.modules))")
    res = subprocess.run([sys.executable, "-c", code], cwd=REPO_ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]"
