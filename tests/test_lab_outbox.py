"""The laboratory store's local side, without a server: the URL a rig may name, the outbox in the run
index, the sender's back-off, and what a rig does when the server does not answer (a closed port)."""

from __future__ import annotations

import socket
import threading
import time
from datetime import UTC, datetime
from pathlib import Path

import pytest

from rig.cli import main
from rig.engine.lab_link import LinkedIndex, open_run_index
from rig.engine.outbox import Forwarder, Outbox, OutboxItem, retry_delay
from rig.engine.runstore import IndexUnavailable, RunIndex
from rig.store_url import StoreUrlError, check_store_url, server_name, store_url


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])  # nothing listens there once the socket is closed


def _until(condition, timeout: float = 20.0) -> bool:
    """Poll ``condition`` (the sender thread works on its own) until it holds or ``timeout`` passes."""
    deadline = time.monotonic() + timeout
    while not condition() and time.monotonic() < deadline:
        threading.Event().wait(0.01)
    return bool(condition())


def test_a_url_with_a_password_is_refused():
    assert check_store_url("postgresql://lab-db:5432/sixcal") == "postgresql://lab-db:5432/sixcal"
    assert check_store_url("postgresql:///sixcal?service=lab")
    with pytest.raises(StoreUrlError, match="PGPASSWORD"):
        check_store_url("postgresql://rig:secret@lab-db/sixcal")
    with pytest.raises(StoreUrlError, match="not a postgresql:// URL"):
        check_store_url("sqlite:///runs/index.sqlite")
    assert server_name("postgresql://rig@lab-db:5433/sixcal") == "postgresql://lab-db:5433/sixcal"


def test_the_rig_file_names_the_store_before_the_laboratory_file(tmp_path):
    lab = tmp_path / "laboratory.yaml"
    lab.write_text("name: Lab\naddress: Street 1\nhistory: postgresql://lab-db/sixcal\n")
    assert store_url(None, lab) == "postgresql://lab-db/sixcal"
    assert store_url("postgresql://other/sixcal", lab) == "postgresql://other/sixcal"
    assert store_url(None, tmp_path / "none.yaml") is None
    # the repository's own laboratory file names none: make demo needs no server
    assert store_url(None) is None


def test_a_rig_file_with_a_password_in_its_history_is_refused(tmp_path):
    from rig.config import DEFAULT_SIM_RIG, load_rig
    from rig.diagnostics import DiagnosticError
    from rig.kinds import registry  # noqa: F401 - the instrument kinds a rig file may name

    f = tmp_path / "rig.yaml"
    f.write_text(DEFAULT_SIM_RIG.read_text().replace("include_path: [../procedures]", "include_path: []")
                 + "\nhistory: postgresql://rig:secret@lab-db/sixcal\n")
    with pytest.raises(DiagnosticError, match="password"):
        load_rig(f)


def test_retries_double_up_to_the_cap():
    assert [retry_delay(n, 2.0, 60.0) for n in range(1, 8)] == [2.0, 4.0, 8.0, 16.0, 32.0, 60.0, 60.0]


def test_a_row_queued_again_while_it_was_sent_stays_queued(tmp_path):
    outbox = Outbox(tmp_path / "index.sqlite")
    outbox.put("run", "r1")
    [sent] = outbox.pending()
    outbox.put("run", "r1")  # a newer write of the run, while the older one was on its way
    outbox.done(sent)
    [left] = outbox.pending()
    assert left.version == sent.version + 1
    outbox.done(left)
    assert outbox.pending() == []


def test_without_a_laboratory_store_a_run_writes_the_plain_index(tmp_path):
    index = open_run_index(tmp_path, timeout=1.0)
    assert type(index) is RunIndex


def test_a_run_goes_on_while_the_server_does_not_answer(tmp_path):
    port = _closed_port()
    index = open_run_index(tmp_path, timeout=1.0, lab_url=f"postgresql://rig@127.0.0.1:{port}/sixcal")
    assert isinstance(index, LinkedIndex)
    index.forwarder.stop()  # this test drives the rounds itself
    index.add_run("r1", procedure="tilt", sensor="0083", rig="rig-a", simulated=True,
                  started=datetime(2026, 12, 14, tzinfo=UTC), directory=tmp_path / "r1")
    index.set_status("r1", "completed", ended=datetime(2026, 12, 14, 1, tzinfo=UTC), message="ok")
    assert index.run("r1")["status"] == "completed"  # the local index has it all
    report = index.forwarder.flush()
    assert report.sent == 0 and report.left == 1
    assert f"postgresql://127.0.0.1:{port}/sixcal cannot be reached" in (report.error or "")
    [item] = index.outbox.pending()
    assert (item.key, item.attempts) == ("r1", 1) and f"127.0.0.1:{port}" in (item.error or "")


def test_the_sender_backs_off_and_delivers_when_the_store_answers(tmp_path):
    answers = threading.Event()
    tries: list[str] = []

    def send(item: OutboxItem) -> None:
        tries.append(item.key)
        if not answers.is_set():
            raise IndexUnavailable("the laboratory store postgresql://lab-db/sixcal cannot be reached: refused")

    outbox = Outbox(tmp_path / "index.sqlite")
    sender = Forwarder(outbox, send, first_retry=0.01, max_retry=0.05)
    outbox.put("run", "r1")
    sender.poke()
    try:
        assert _until(lambda: sender.failures >= 3 and outbox.pending()[0].attempts >= 3)
        assert len(tries) >= 3
        answers.set()
        assert _until(lambda: not outbox.pending())
        assert _until(lambda: not sender.running)  # an empty outbox keeps no thread
        outbox.put("run", "r2")
        sender.poke()
        assert _until(lambda: not outbox.pending() and tries[-1] == "r2")
    finally:
        sender.stop(5)


def test_rig_sync_names_the_server_that_does_not_answer(tmp_path, capsys):
    port = _closed_port()
    lab = tmp_path / "laboratory.yaml"
    lab.write_text(f"name: Lab\naddress: Street 1\nhistory: postgresql://127.0.0.1:{port}/sixcal\n")
    runs = tmp_path / "runs"
    runs.mkdir()
    assert main(["sync", "--runs-dir", str(runs), "--lab", str(lab)]) == 3
    assert f"postgresql://127.0.0.1:{port}/sixcal cannot be reached" in capsys.readouterr().err
    assert main(["db", "upgrade", "--lab", str(lab)]) == 3
    capsys.readouterr()


def test_rig_sync_without_a_laboratory_store_says_so(tmp_path, capsys):
    lab = tmp_path / "laboratory.yaml"
    lab.write_text("name: Lab\naddress: Street 1\n")
    assert main(["sync", "--runs-dir", str(tmp_path), "--lab", str(lab)]) == 2
    assert "no laboratory store configured" in capsys.readouterr().err


def test_the_engine_does_not_load_psycopg_for_a_plain_index(tmp_path):
    import subprocess
    import sys

    code = ("import sys; from pathlib import Path; from rig.engine.lab_link import open_run_index; "
            f"open_run_index(Path({str(tmp_path)!r})).check(); print('psycopg' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=Path(__file__).resolve().parent.parent)
    assert out.stdout.strip() == "False"


def test_a_procedures_certificate_step_journals_the_unreachable_register_and_the_run_ends(tmp_path):
    from rig.config import DEFAULT_SIM_RIG
    from tests.crafted_runs import PROCEDURE
    from tests.engine_runs import journal_dicts, plan_for, run

    port = _closed_port()
    rig = tmp_path / "rig-a.yaml"
    rig.write_text(DEFAULT_SIM_RIG.read_text().replace("include_path: [../procedures]", "include_path: []")
                   + f"\nhistory: postgresql://rig@127.0.0.1:{port}/sixcal\n")
    out = run(plan_for(tmp_path, PROCEDURE, rig=rig), tmp_path, rig=rig)
    assert out.status == "completed", out.message
    [cert] = [e for e in journal_dicts(out.run_dir) if e["event"] == "analysis" and e["method"] == "certificate"]
    assert cert["status"] == "failed" and f"postgresql://127.0.0.1:{port}/sixcal cannot be reached" in cert["message"]
    assert not list(out.run_dir.glob("certificate-*"))
    # the run's rows are in its own index and queued for the laboratory store
    assert RunIndex(out.run_dir.parent / "index.sqlite").run(out.run_dir.name)["status"] == "completed"
    assert out.run_dir.name in {i.key for i in Outbox(out.run_dir.parent / "index.sqlite").pending()}
