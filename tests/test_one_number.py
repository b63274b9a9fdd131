"""One result, one number: the run summary, ``rig show``, ``rig history``, the TUI's History and the
certificate print the same value with the same U, rounded by the one rule (rig/result_text.py)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from rig.cli import main
from rig.config import REPO_ROOT
from rig.result_text import significant, value_text


@pytest.fixture(scope="module")
def earth_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """A short earth-reference run of 0083 (one 10 min stream) and its end-of-run summary."""
    runs = tmp_path_factory.mktemp("one-number") / "runs"
    mp = pytest.MonkeyPatch()
    mp.chdir(REPO_ROOT)
    import contextlib
    import io

    err = io.StringIO()
    out = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        rc = main(["run", "procedures/earth_reference.yaml", "--sim", "--sensor", "0083", "--yes",
                   "--set", "duration=10 min", "--set", "streams=[stream1]", "--runs-dir", str(runs)])
    mp.undo()
    assert rc == 0, err.getvalue()
    return Path(out.getvalue().splitlines()[0]), err.getvalue()


def _expected(run_dir: Path) -> dict[str, str]:
    """Each result's text as the certificate rounds it (the budget's own rounded result)."""
    earth = json.loads((run_dir / "results" / "earth-rotation-stream1.json").read_text())
    gravity = json.loads((run_dir / "results" / "gravity-HNZ-stream1.json").read_text())
    v, g = earth["vertical"], gravity
    assert v["uncertainty"]["result"] == value_text(v["scale_factor"], v["uncertainty"]["expanded"])
    return {"earth-rotation-stream1": f"HJZ {v['uncertainty']['result']} {earth['unit']}",
            "gravity-HNZ-stream1": f"HNZ {g['uncertainty']['result']} {g['unit']}"}


def test_summary_show_history_and_tui_print_the_same_strings(earth_run, capsys):
    from rig.engine.runstore import RunIndex
    from rig.tui.history_view import detail_lines, shown_status

    run_dir, summary = earth_run
    runs = run_dir.parent
    expected = _expected(run_dir)
    earth = json.loads((run_dir / "results" / "earth-rotation-stream1.json").read_text())
    total = value_text(earth["total"]["scale_factor"], earth["total"]["uncertainty"]["expanded"])

    capsys.readouterr()
    assert main(["show", str(run_dir)]) == 0
    show = capsys.readouterr().out
    assert main(["history", "0083", "--runs-dir", str(runs)]) == 0
    history = capsys.readouterr().out
    index = RunIndex(runs / "index.sqlite")
    row = index.run(run_dir.name)
    assert row is not None
    row["shown"] = shown_status(row, None)
    tui = "\n".join(detail_lines(row, index.results(run_dir.name)))
    from rig.engine.journal import read_journal
    from rig.tui.app import describe

    log = "\n".join(describe(e).plain for e in read_journal(run_dir) if e.event == "analysis")

    for name, text in expected.items():
        assert f"{name:<34} {text} (k = 2)  PASS" in summary
        assert re.search(rf"{re.escape(name)} +{re.escape(text)}\n", show)
        assert re.search(rf"{re.escape(name)} +{re.escape(text)}\n", history)
        assert f"{name}: {text}" in tui
    assert f"analysis earth-rotation: ok - {expected['earth-rotation-stream1']}" in log  # the TUI's Run log
    assert f"analysis gravity: ok - {expected['gravity-HNZ-stream1']}" in log
    for view in (summary, show, history, tui, log):
        assert "HJ*" not in view and total not in view  # the vertical gyro, never the "total"


def test_the_certificate_conformity_table_prints_its_results_table_numbers(earth_run, tmp_path):
    from rig.cli_certificate import issue_certificate

    run_dir, _ = earth_run
    cert, _ = issue_certificate([run_dir], out_dir=tmp_path, index=tmp_path / "index.sqlite")
    results = {a.channel: a.primary.result for a in cert.results}
    scale = [c for c in cert.conformity if c.quantity.startswith("scale factor")]
    assert {c.channel for c in scale} == {"HJZ", "HNZ"}
    for c in scale:
        assert c.result == results[c.channel]  # 413225 ± 11245 beside 413000 ± 11000 before
        assert c.guard_band_text == significant(c.guard_band, 2)
    expected = _expected(run_dir)
    assert f"HJZ {results['HJZ']} counts/(rad/s)" == expected["earth-rotation-stream1"]
    data = json.loads(next(tmp_path.glob("certificate-*.json")).read_text())
    assert all(c["result"] == results[c["channel"]] for c in data["conformity"]
               if c["channel"] in results and c["quantity"].startswith("scale factor"))


def test_the_rounding_rule():
    assert value_text(200720.6, 380.7) == "200720 ± 380"
    assert value_text(413225.0, 11245.0) == "413000 ± 11000"
    assert value_text(201866.3, 2124.2) == "201900 ± 2100"
    assert value_text(0.0123456, 0.00096) == "0.01235 ± 0.00096"
    assert value_text(201231.3, None) == "201231"  # no U: six significant digits, never "(U, k=2)"
    assert significant(2124.19, 2) == "2100" and significant(0.0031234, 2) == "0.0031"


def test_previous_calibration_and_method_difference_use_the_same_rule():
    from rig.certificate.model import PreviousCalibration

    prev = PreviousCalibration(channel="HJZ", method="tilt table", certificate="SXC-2026-000001",
                               calibration_end="2026-12-01T00:00:00", scale_factor=200720.6,
                               expanded_uncertainty=380.7, drift=12.0, drift_per_year=None, drift_en=0.01234)
    assert prev.result == "200720 ± 380" and prev.drift_en_text == "+0.01"


def test_malformed_result_contents_show_nothing_rather_than_fail():
    from rig.noise_text import noise_texts
    from rig.result_text import shown_results

    for bad in [{"results": {"HJX": {"noise": {"fit": []}}}}, {"results": []},
                {"results": {"HJX": {"noise": {"fit": {"coefficients": {"N": 3}}}}}}]:
        assert noise_texts(bad, None) == []
    for bad in [{"vertical": []}, {"vertical": {"scale_factor": "x"}}, {"gyros": {"HJX": 3}},
                {"scale_factor": float("nan")}]:
        assert shown_results(bad, "HJX") == []
    (s,) = shown_results({"scale_factor": 1.0, "uncertainty": {"expanded": -1.0}}, "HJX")
    assert s.expanded is None  # a U that is no uncertainty is not shown as one
