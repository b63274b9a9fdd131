"""A certificate of a run that has not ended: refused (exit 2, naming the run) while it runs or after
it was interrupted, PROVISIONAL on every page and in the JSON with ``--provisional``; the run's own
certificate step is accepted at its last step only."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from pypdf import PdfReader

from rig.certificate.model import Certificate
from rig.cli import main
from rig.config import DEFAULT_SIM_RIG
from rig.engine.events import Analysis
from rig.engine.journal import read_journal
from rig.history import History
from tests.engine_runs import go, plan_for

# position 1 of the HJY tilt table, a certificate step that is not the last, more recording (while
# which the command line is asked for certificates), and the run's own certificate as its last step
PROCEDURE = """
    procedure: tilt_then_more
    requires: [imu, table]
    steps:
      - table.home
      - wait: 30 s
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
      - analyze: {method: tilt, channel: HJY, segments: tilt/HJY/pos1}
      - analyze: {method: certificate}
      - record: 2 min
      - analyze: {method: certificate}
    """


def _certificate_steps(run_dir: Path) -> list[Analysis]:
    return [e for e in read_journal(run_dir) if isinstance(e, Analysis) and e.method == "certificate"]


@pytest.fixture(scope="module")
def during(tmp_path_factory):
    """The run, with what ``rig certificate`` answered while it was running (exit status, stderr)."""
    tmp = tmp_path_factory.mktemp("incomplete")
    plan = plan_for(tmp, PROCEDURE)
    asked: dict[str, tuple[int, str]] = {}

    async def ask(engine):
        import contextlib
        import io

        while not _certificate_steps(engine.run_dir):  # the mid-run certificate step has been tried
            await engine.clock.sleep(5.0)
        for key, argv in {"plain": ["certificate", str(engine.run_dir)],
                          "all": ["certificate", "--all", str(engine.run_dir.parent)],
                          "provisional": ["certificate", str(engine.run_dir), "--provisional",
                                          "--out", str(tmp / "provisional")]}.items():
            err = io.StringIO()
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                try:
                    code = main(argv)
                except SystemExit as exc:  # an unknown option (argparse) must not end the run's loop
                    code = int(exc.code or 0)
            asked[key] = (code, err.getvalue())

    out = go(plan, DEFAULT_SIM_RIG, tmp, ask)
    assert out.status == "completed", out.message
    return out.run_dir, asked, tmp


def test_a_running_run_is_refused_naming_it(during):
    run_dir, asked, _ = during
    code, err = asked["plain"]
    assert code == 2, err  # was 0: SXC-…01 from position 1 only, and a history row
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"{run_dir}: not certified: it is still running, held by `rig run` (pid " in err
    assert "--provisional" in err
    code, err = asked["all"]  # --all leaves the running run out (and then has nothing to certify)
    assert code == 2 and f"{run_dir} left out: it is still running" in err, err


def test_provisional_is_marked_on_every_page_and_in_the_json_and_enters_no_history(during):
    run_dir, asked, tmp = during
    code, err = asked["provisional"]
    assert code == 0, err
    (path,) = (tmp / "provisional").glob("certificate-0083-*.json")
    cert = Certificate.model_validate_json(path.read_text())
    mark = f"PROVISIONAL — run {run_dir.name} not complete"
    assert cert.provisional == mark and cert.procedures[0].status == "running"
    assert json.loads(path.read_text())["provisional"] == mark
    pages = [p.extract_text() for p in PdfReader(path.with_suffix(".pdf")).pages]
    assert len(pages) >= 3
    for i, text in enumerate(pages, 1):
        assert mark in text, f"page {i} lacks the mark"
    issued = {e.certificate for e in History(run_dir.parent / "index.sqlite").entries("0083")}
    assert cert.number not in issued  # a provisional certificate is no previous calibration


def test_the_runs_own_certificate_step_is_accepted_at_its_last_step_only(during):
    run_dir, _, _ = during
    mid, last = _certificate_steps(run_dir)
    assert mid.status == "failed" and mid.message.endswith(
        "not certified: a run's own certificate step must be its last; this is step 23, and the run goes on "
        "to step 25"), mid
    assert last.status == "ok", last
    cert = Certificate.model_validate_json((run_dir / last.result["files"]["json"]).read_text())
    assert cert.provisional is None and cert.procedures[0].status == "running its last step (this certificate)"
    assert cert.number in {e.certificate for e in History(run_dir.parent / "index.sqlite").entries("0083")}


def test_after_the_run_ended_the_certificate_is_issued(during, capsys):
    run_dir, _, tmp = during
    assert main(["certificate", str(run_dir), "--out", str(tmp / "after")]) == 0
    (path,) = (tmp / "after").glob("certificate-0083-*.json")
    cert = Certificate.model_validate_json(path.read_text())
    assert cert.provisional is None and cert.procedures[0].status == "completed"


def test_an_interrupted_run_is_refused_naming_it(during, tmp_path, capsys):
    run_dir, _, _ = during
    copy = tmp_path / "runs" / run_dir.name
    shutil.copytree(run_dir, copy)
    # as a process killed before its end leaves it: no run_end line, nobody holds the lock
    lines = (copy / "journal.jsonl").read_text().splitlines(keepends=True)
    (copy / "journal.jsonl").write_text("".join(line for line in lines if '"run_end"' not in line))
    capsys.readouterr()
    assert main(["certificate", str(copy)]) == 2
    err = capsys.readouterr().err
    assert f"{copy}: not certified: it was interrupted (its journal has no run_end" in err and "rig resume" in err
    assert main(["certificate", str(copy), "--provisional", "--out", str(tmp_path / "out")]) == 0
    (path,) = (tmp_path / "out").glob("*.json")
    cert = Certificate.model_validate_json(path.read_text())
    assert cert.provisional == f"PROVISIONAL — run {copy.name} not complete"
    assert cert.procedures[0].status == "interrupted"
