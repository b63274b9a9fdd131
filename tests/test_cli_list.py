"""Listings: rig sensors, rig procedures, rig runs [--sensor] [--status], rig show RUN, each with --json."""

from __future__ import annotations

import json

import pytest

from rig.cli import main
from rig.procedure.plan import Plan


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """A completed self-noise run of 0083 and an aborted tilt run of 0110."""
    import os

    from rig.config import REPO_ROOT

    runs = tmp_path_factory.mktemp("list") / "runs"
    answers = runs.parent / "abort.yaml"
    answers.write_text("- abort\n- ready\n")  # the second prompt never comes
    cwd = os.getcwd()
    os.chdir(REPO_ROOT)
    try:
        assert main(["run", "procedures/self_noise.yaml", "--sim", "--sensor", "0083", "--set", "duration=1min",
                     "--runs-dir", str(runs)]) == 0
        assert main(["run", "procedures/fog_tilt_table.yaml", "--sim", "--sensor", "0110", "--answers", str(answers),
                     "--runs-dir", str(runs)]) == 130
    finally:
        os.chdir(cwd)
    return runs


def _json(capsys, argv):
    capsys.readouterr()
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_sensors_lists_the_inventory_with_nc_channels(capsys):
    data = _json(capsys, ["sensors", "--json"])
    assert len(data) == 20
    s0025 = next(d for d in data if d["serial"] == "0025")
    assert s0025["not_connected"] == ["HJY"] and s0025["channels"]["HJX"]["scale_factor"] == 200217
    assert main(["sensors"]) == 0
    assert "0025    IMU50  200217  nc" in capsys.readouterr().out


def test_procedures_lists_the_library(capsys, repo):
    data = _json(capsys, ["procedures", "--json"])
    names = {d["procedure"] for d in data}
    assert {"self_noise", "fog_tilt_table", "heat_soak"} <= names
    noise = next(d for d in data if d["procedure"] == "self_noise")
    assert noise["parameters"]["duration"]["default"] == "1 h" and noise["requires"] == ["imu"]


def test_runs_filters_by_sensor_and_status_and_gives_the_reason(capsys, two_runs):
    every = _json(capsys, ["runs", "--runs-dir", str(two_runs), "--json"])
    assert sorted(r["status"] for r in every) == ["aborted", "completed"]
    aborted = _json(capsys, ["runs", "--runs-dir", str(two_runs), "--status", "aborted,failed", "--json"])
    assert [r["sensor"] for r in aborted] == ["0110"] and aborted[0]["message"] == "operator answered 'abort'"
    only = _json(capsys, ["runs", "--runs-dir", str(two_runs), "--sensor", "0083", "--json"])
    assert [r["status"] for r in only] == ["completed"]
    assert main(["runs", "--runs-dir", str(two_runs), "--status", "aborted"]) == 0
    out = capsys.readouterr().out
    assert "aborted  operator answered 'abort'" in out and "self_noise" not in out


def test_show_gives_plan_status_reason_and_results(capsys, two_runs):
    (noise,) = two_runs.glob("*-self_noise-0083")
    d = _json(capsys, ["show", noise.name, "--runs-dir", str(two_runs), "--json"])
    from ruamel.yaml import YAML

    # the plan as run, its steps numbered as `rig validate` numbers them (a labelled record is three)
    plan = Plan.model_validate(YAML(typ="safe").load((noise / "procedure.yaml").read_text()))
    steps = plan.last_index
    assert steps > len(plan.actions)
    assert d["status"] == "completed" and d["plan"]["procedure"] == "self_noise" and d["plan"]["steps"] == steps
    assert d["plan"]["parameters"]["duration"] == "1min"
    assert any(r["name"].startswith("allan") for r in d["results"])
    (tilt,) = two_runs.glob("*-fog_tilt_table-0110")
    assert main(["show", str(tilt)]) == 0
    assert "status    aborted: operator answered 'abort'" in capsys.readouterr().out


def test_listing_mistakes_exit_2(capsys, tmp_path):
    assert main(["show", "nosuch", "--runs-dir", str(tmp_path)]) == 2
    assert "rig show: error: no run 'nosuch'" in capsys.readouterr().err
    assert main(["procedures", "--dir", str(tmp_path / "none")]) == 2
    assert main(["sensors", "--sensors", str(tmp_path / "none.yaml")]) == 2
    assert "none.yaml:1:1: cannot read file" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["runs", "--status", "finished"])
    assert exc.value.code == 2
    assert main(["runs", "--runs-dir", str(tmp_path)]) == 0
    assert f"no runs in {tmp_path}" in capsys.readouterr().out
