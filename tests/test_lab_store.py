"""The laboratory store on a real PostgreSQL server (tests/pg_server.py starts one; skipped, saying
why, where no server binaries can be had): one gap-free certificate counter for every rig, nothing
lost while the server is away, every rig's runs in ``rig history``, and the schema upgrade."""

from __future__ import annotations

import hashlib
import json
import threading
import time
from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest

from rig.cli import main
from rig.engine.lab_link import LinkedIndex, open_run_index
from rig.engine.lab_pg import LAB_VERSION, LabDatabase, LabRunStore
from rig.engine.runstore import IndexUnavailable, ResultRow, RunRow
from rig.engine.store import LabStoreSchema, LabStoreUnavailable
from rig.lab_register import LabRegister, Registration
from tests.pg_server import PgServer

pytestmark = pytest.mark.xdist_group("lab_store")


@pytest.fixture(scope="module")
def pg():
    server = PgServer()
    yield server
    server.close()


@pytest.fixture
def lab_url(pg):
    url = pg.new_database()
    assert LabDatabase(url).upgrade() == list(range(1, LAB_VERSION + 1))
    return url


def _writer(folder: Path, serial: str, runs: list[str], fail_at: set[int] | None = None):
    """A certificate writer as issue_certificate hands one: a file named after the number."""
    calls = [0]

    def write(number: str) -> Registration:
        calls[0] += 1
        f = folder / f"certificate-{serial}-{number}.json"
        f.write_text(json.dumps({"number": number, "serial": serial}))
        if fail_at and calls[0] == min(fail_at):  # a writer that fails removes what it wrote
            f.unlink()
            raise OSError(f"disk refused {f.name}")
        # a registration the server refuses after the files were written (no serial: NOT NULL)
        refused = bool(fail_at) and calls[0] == max(fail_at)
        return Registration(serial=None if refused else serial, runs=runs,  # type: ignore[arg-type]
                            issued=datetime.now(UTC).date().isoformat(), provisional=False,
                            certificate={"number": number}, files={"json": f})

    return write


def test_two_rigs_issuing_50_each_at_once_get_100_consecutive_numbers(lab_url, tmp_path):
    barrier = threading.Barrier(2)
    issued: dict[str, list[str]] = {"rig-a": [], "rig-b": []}
    errors: list[BaseException] = []
    failed = {"rig-a": 0, "rig-b": 0}

    def rig(name: str, fail_at: set[int]) -> None:
        folder = tmp_path / name
        folder.mkdir()
        register = LabRegister(lab_url)  # each rig its own connections
        write = _writer(folder, "0083", [f"{name}-run"], fail_at)
        barrier.wait()
        while len(issued[name]) < 50:
            try:
                issued[name].append(register.issue("0083", datetime.now(UTC), write))
            except (OSError, IndexUnavailable):
                failed[name] += 1  # the failed one took no number; the rig tries again
                continue
            except BaseException as exc:  # noqa: BLE001 - reported by the main thread
                errors.append(exc)
                return

    t0 = time.perf_counter()
    threads = [threading.Thread(target=rig, args=("rig-a", set())), threading.Thread(target=rig, args=("rig-b", {7, 30}))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    took = time.perf_counter() - t0
    assert not errors and failed == {"rig-a": 0, "rig-b": 2}
    numbers = issued["rig-a"] + issued["rig-b"]
    seqs = sorted(int(n.rsplit("-", 1)[1]) for n in numbers)
    assert len(set(numbers)) == 100
    assert seqs == list(range(1, 101))  # distinct, consecutive, no gap from the two failed issues
    # both rigs drew while the other did: neither got one block of 50
    a = sorted(int(n.rsplit("-", 1)[1]) for n in issued["rig-a"])
    assert a != list(range(a[0], a[0] + 50))
    register = LabRegister(lab_url).certificates()
    assert [r["seq"] for r in register] == list(range(1, 101))
    for row in register:  # the hash registered is the file's that bears the number
        rig = "rig-a" if row["number"] in issued["rig-a"] else "rig-b"
        f = tmp_path / rig / next(iter(row["files"]))
        assert hashlib.sha256(f.read_bytes()).hexdigest() == row["files"][f.name]
    # the files of the two issues that failed are gone: their numbers went to later certificates
    assert len(list((tmp_path / "rig-b").glob("*.json"))) == 50
    print(f"\n100 certificates from 2 rigs in {took:.2f} s")


def _run(i: int, rig: str, start: datetime) -> RunRow:
    return RunRow(id=f"{start:%Y%m%dT%H%M%SZ}-tilt-0083-{rig}", procedure="tilt", sensor="0083", rig=rig,
                  simulated=True, started=start.isoformat(), ended=None, status="running",
                  directory=f"/runs/{rig}/{i}", message=None)


def _result(name: str) -> ResultRow:
    return ResultRow(name=name, sensor="0083", channel="HJY", value=410000.0 + len(name), uncertainty=50.0,
                     unit="counts/(rad/s)", created=datetime.now(UTC).isoformat(), payload={"name": name})


def _wait_until(condition, timeout: float = 30.0) -> bool:
    """Poll ``condition`` (the sender thread works on its own) until it holds or ``timeout`` passes."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        threading.Event().wait(0.05)
    return condition()


def test_a_server_stopped_midway_and_started_again_loses_no_row(pg, lab_url, tmp_path):
    index = open_run_index(tmp_path / "runs", timeout=5.0, lab_url=lab_url)
    assert isinstance(index, LinkedIndex)
    index.forwarder.first_retry = 0.05  # the test need not wait the seconds a rig does
    lab = LabRunStore(lab_url)
    t0 = datetime(2026, 12, 14, 2, 0, tzinfo=UTC)
    runs = [_run(i, "rig-a", t0 + timedelta(hours=i)) for i in range(6)]
    try:
        for r in runs[:3]:
            index.add_run(r.id, procedure=r.procedure, sensor=r.sensor, rig=r.rig, simulated=True,
                          started=datetime.fromisoformat(r.started), directory=Path(r.directory))
            index.add_result(r.id, _result(f"tilt-{r.id[-5:]}"))
        assert _wait_until(lambda: len(lab.runs()) == 3 and not index.outbox.pending())

        pg.stop()
        written = time.perf_counter()
        for r in runs[3:]:  # the run goes on: local writes only, the rows wait in the outbox
            index.add_run(r.id, procedure=r.procedure, sensor=r.sensor, rig=r.rig, simulated=True,
                          started=datetime.fromisoformat(r.started), directory=Path(r.directory))
            index.add_result(r.id, _result("tilt-late"))
        index.set_status(runs[0].id, "completed", ended=t0 + timedelta(minutes=30), message="done")
        written = time.perf_counter() - written
        assert {i.key for i in index.outbox.pending()} == {runs[0].id} | {r.id for r in runs[3:]}
        assert _wait_until(lambda: index.forwarder.failures >= 2)  # it tried, and backs off
        failed = index.outbox.pending()
        assert all(i.attempts >= 1 and f"127.0.0.1:{pg.port}" in (i.error or "") for i in failed[:1])
        with pytest.raises(LabStoreUnavailable, match=f"127.0.0.1:{pg.port}"):
            lab.runs()
    finally:
        pg.start()
    index.forwarder.poke()
    assert _wait_until(lambda: not index.outbox.pending())
    index.forwarder.stop(5)
    got = {r["id"]: r for r in lab.runs()}
    assert set(got) == {r.id for r in runs}
    assert got[runs[0].id]["status"] == "completed" and got[runs[0].id]["message"] == "done"
    assert all(len(lab.results(r.id)) == 1 for r in runs)
    print(f"\n7 local writes while the server was down: {written * 1000:.0f} ms")


def _rig_file(tmp: Path, name: str, url: str) -> Path:
    from rig.config import DEFAULT_SIM_RIG

    text = DEFAULT_SIM_RIG.read_text()
    text = text.replace("name: FFB tilt/step rig (simulated)", f"name: {name}", 1)
    text = text.replace("include_path: [../procedures]", "include_path: []")
    f = tmp / f"{name}.yaml"
    f.write_text(text + f"\nhistory: {url}\n")
    return f


def test_rig_history_lists_the_runs_of_both_rigs_in_order(lab_url, tmp_path, capsys):
    lab = LabRunStore(lab_url)
    t0 = datetime(2026, 12, 1, 8, 0, tzinfo=UTC)
    order = ["rig-b", "rig-a", "rig-b", "rig-a"]
    for i, rig in enumerate(order):  # each rig sends its own; they interleave in time
        lab.replace_run(_run(i, rig, t0 + timedelta(days=i)), [_result(f"tilt-{i}")])
    lab.replace_run(_run(9, "rig-a", t0).model_copy(update={"sensor": "0084", "id": "other"}), [])
    rig_file = _rig_file(tmp_path, "rig-a", lab_url)

    assert main(["history", "0083", "--runs-dir", str(tmp_path / "nothing"), "--rig", str(rig_file), "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert [r["rig"] for r in obj["runs"]] == order
    assert [r["started"] for r in obj["runs"]] == sorted(r["started"] for r in obj["runs"])

    assert main(["history", "0083", "--runs-dir", str(tmp_path / "nothing"), "--rig", str(rig_file)]) == 0
    out = capsys.readouterr().out
    lines = [ln for ln in out.splitlines() if "-tilt-0083-" in ln and ln.startswith("  2026")]
    assert [ln.split()[1] for ln in lines] == order
    assert f"127.0.0.1:{LabRunStore(lab_url).server.split(':')[-1]}" in out


def test_upgrading_a_version_1_store_keeps_its_rows(pg, tmp_path, capsys):
    url = pg.new_database()
    db = LabDatabase(url)
    assert db.upgrade(up_to=1) == [1]
    import psycopg

    with psycopg.connect(url) as conn:  # a certificate registered by a Sixcal of schema 1
        conn.execute("UPDATE certificate_counter SET last = 1")
        conn.execute("INSERT INTO certificates (number, seq, serial, runs, issued, provisional, certificate) "
                     "VALUES ('SXC-2026-000001', 1, '0083', '[\"r1\"]', '2026-12-01', false, '{}')")
    with pytest.raises(LabStoreSchema, match="rig db upgrade"):
        LabRegister(url).certificates()
    lab_file = tmp_path / "laboratory.yaml"
    lab_file.write_text(f"name: Lab\naddress: Street 1\nhistory: {url}\n")
    assert main(["db", "version", "--lab", str(lab_file)]) == 0
    assert "schema version 1 (this Sixcal: 2); run `rig db upgrade`" in capsys.readouterr().out
    assert main(["db", "upgrade", "--lab", str(lab_file)]) == 0
    assert "upgraded to version 2 (applied 2)" in capsys.readouterr().out
    assert main(["db", "upgrade", "--lab", str(lab_file)]) == 0
    assert "already at version 2" in capsys.readouterr().out
    rows = LabRegister(url).certificates()
    assert [(r["number"], r["files"]) for r in rows] == [("SXC-2026-000001", {})]
    # and the counter goes on after the certificate of schema 1
    n = LabRegister(url).issue("0083", datetime(2026, 12, 2, tzinfo=UTC), _writer(tmp_path, "0083", ["r2"]))
    assert n == "SXC-2026-000002"


def test_two_rigs_certify_in_one_register_and_none_while_it_is_away(pg, tmp_path, capsys):
    """A run's certificate cannot be numbered while the register is away: exit 3, the server named,
    no file; the runs stay and the certificate is made once it answers."""
    from tests.crafted_runs import PROCEDURE
    from tests.engine_runs import plan_for, run

    url = pg.new_database()
    LabDatabase(url).upgrade()
    rig_file = _rig_file(tmp_path, "rig-a", url)
    procedure = PROCEDURE.replace("      - analyze: {method: certificate}\n", "")
    out = run(plan_for(tmp_path, procedure, rig=rig_file), tmp_path, rig=rig_file)
    assert out.status == "completed", out.message
    pg.stop()
    try:
        assert main(["certificate", str(out.run_dir), "--out", str(tmp_path / "out")]) == 3
        err = capsys.readouterr().err
        assert f"127.0.0.1:{pg.port}" in err and "no certificate number can be issued" in err
        assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())
    finally:
        pg.start()
    # a certificate whose PDF cannot be made takes no number and leaves no half of itself
    bad = tmp_path / "bad.typ"
    bad.write_text("#let x = (\n")
    with pytest.raises(Exception, match="(?i)typst|unclosed|expected|compil"):
        main(["certificate", str(out.run_dir), "--out", str(tmp_path / "out"), "--template", str(bad)])
    capsys.readouterr()
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())
    assert LabRegister(url).certificates() == []
    assert main(["certificate", str(out.run_dir), "--out", str(tmp_path / "out")]) == 0
    capsys.readouterr()
    [row] = LabRegister(url).certificates()
    assert row["number"].endswith("-000001") and row["serial"] == "0083" and row["runs"] == [out.run_dir.name]
    # rig sync sends the run (its outbox may have been left by the run's process) and finds the certificate there
    assert main(["sync", "--runs-dir", str(out.run_dir.parent), "--rig", str(rig_file)]) == 0
    said = capsys.readouterr().out
    assert "1 run(s)" in said and "0 registered, 0 already there" in said  # --out: not in the run directory
    assert [r["id"] for r in LabRunStore(url).runs("0083")] == [out.run_dir.name]

    # a second rig's run of the same sensor, ending in its own certificate: numbered by the same register,
    # and its "previous calibration and drift" is the first rig's certificate, read from the shared store
    rig_b = _rig_file(tmp_path, "rig-b", url)
    (tmp_path / "b").mkdir()
    later = (datetime.now(UTC) + timedelta(days=30)).timestamp()  # a month after the first calibration
    second = run(plan_for(tmp_path / "b", PROCEDURE, rig=rig_b), tmp_path / "b", rig=rig_b, start_time=later)
    assert second.status == "completed", second.message
    [cert_file] = second.run_dir.glob("certificate-*.json")
    cert = json.loads(cert_file.read_text())
    assert cert["number"].endswith("-000002")
    assert [(p["channel"], p["certificate"]) for p in cert["previous"]] == [("HJY", row["number"])]
    assert main(["history", "0083", "--rig", str(rig_b), "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert [r["rig"] for r in obj["runs"]] == ["rig-a", "rig-b"]
    assert [c["certificate"] for c in obj["calibrations"]] == [row["number"], cert["number"]]
    assert obj["calibrations"][1]["drift"] is not None
