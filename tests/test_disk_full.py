"""A disk that refuses the run's data: the heater goes off and is confirmed, the run ends 'failed' with
its own message, nothing taken is lost (what the disk refused is spilled and ``rig resume`` puts it
back), and a run neither starts nor goes on below the rig file's free-space limit."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import obspy
import pytest

from rig.config import DEFAULT_SIM_RIG, load_rig
from rig.engine import interlocks
from rig.engine.journal import read_journal
from rig.engine.storage import SPILL_ENV, Storage
from tests.engine_runs import go, plan_for

REPO_ROOT = Path(__file__).resolve().parent.parent
HEAT_SOAK = REPO_ROOT / "procedures" / "heat_soak.yaml"


def _rig_file(tmp_path: Path, min_free: str) -> Path:
    """The simulated rig with another free-space limit (0: not watched, so the disk can fill)."""
    text = DEFAULT_SIM_RIG.read_text().replace("min_free_disk: 20 MB", f"min_free_disk: {min_free}")
    text = text.replace("include_path: [../procedures]", f"include_path: [{REPO_ROOT / 'procedures'}]")
    path = tmp_path / "rig.sim.yaml"
    path.write_text(text)
    return path


def _events(run_dir: Path) -> list:
    return list(read_journal(run_dir))


def _check_failed_safely(run_dir: Path, stderr: str, kind: str) -> None:
    events = _events(run_dir)
    set_points = [e for e in events if e.event == "command" and e.method == "set_setpoint"]
    assert set_points, "the procedure never switched the heater on: the test proves nothing"
    safe = [e for e in events if e.event == "safe_state" and e.instrument == "temperature"]
    assert safe and safe[-1].confirmed is True, "the heater-off was not confirmed by read-back"
    end = [e for e in events if e.event == "run_end"]
    assert end and end[-1].status == "failed" and end[-1].message.startswith(f"{kind}: cannot write ")
    assert "safe state confirmed by read-back (temperature: heater off)" in stderr
    assert "Traceback" not in stderr


def _cli(*args: str, env: dict[str, str] | None = None, preexec=None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "rig.cli", *args], cwd=REPO_ROOT, capture_output=True,
                          text=True, env={**os.environ, **(env or {})}, preexec_fn=preexec, timeout=600)


def _limit_file_size(limit: int):
    def apply() -> None:
        import resource

        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return apply


def test_a_write_error_mid_run_leaves_the_heater_off_and_nothing_lost(tmp_path):
    """Every file the run writes is limited to 1 MB (RLIMIT_FSIZE: the kernel refuses the write with
    EFBIG), so the archive's day files fail after about 2.4 simulated hours of a 4 h soak at 35 degC.
    Before, teardown's first journal write raised and the heater-off was never tried."""
    rig = _rig_file(tmp_path, "0 MB")
    spill = tmp_path / "spill"
    env = {SPILL_ENV: str(spill)}
    res = _cli("run", str(HEAT_SOAK), "--rig", str(rig), "--sensor", "0083", "--yes", "--runs-dir",
               str(tmp_path / "runs"), "--set", "temperature=35degC", "--set", "soak=4h", env=env,
               preexec=_limit_file_size(1_000_000))
    assert res.returncode == 1, res.stderr[-3000:]
    (run_dir,) = (tmp_path / "runs").glob("2*")
    _check_failed_safely(run_dir, res.stderr, "file too large")
    assert f"kept in {spill / run_dir.name} (rig resume writes them back)" in res.stderr
    assert list((spill / run_dir.name / "data").rglob("*.D.*")), "the refused samples were not spilled"

    # a day later the operator frees the disk: resume puts the spilled samples back and goes on
    res = _cli("resume", str(run_dir), "--yes", env=env)
    assert res.returncode == 0, res.stderr[-3000:]
    assert not (spill / run_dir.name).exists()
    restored = [e for e in _events(run_dir) if e.event == "repair" and e.what == "spill_restored"]
    assert restored and restored[0].data_files == 6
    st = obspy.read(str(run_dir / "data" / "*" / "*" / "*" / "*" / "*"))
    for tr in st.select(channel="HNZ"):
        assert tr.stats.sampling_rate == 100.0
    # the archive's traces continue without overlap: the spilled records follow the written ones
    gaps = st.select(channel="HJX").get_gaps()
    assert all(g[6] > 0 for g in gaps), f"overlapping records after the restore: {gaps}"
    assert len(gaps) == 1  # the one gap the process's end left (failure to resume), no other


def _tmpfs_available() -> bool:
    return shutil.which("unshare") is not None and subprocess.run(
        ["unshare", "-rm", "sh", "-c", "mount -t tmpfs -o size=1m tmpfs /mnt"], capture_output=True).returncode == 0


@pytest.mark.skipif(not _tmpfs_available(), reason="needs a private tmpfs (unshare -rm and mount)")
def test_a_full_disk_mid_run_frees_its_reserve_and_reports_disk_full(tmp_path):
    """The runs directory on a 3 MB tmpfs (in a private mount namespace): the soak fills it. The run
    ends 'failed' with "disk full", the heater confirmed off, the journal whole thanks to the run's
    space reserve; resumed on a larger disk, the run completes with its spilled samples back."""
    rig = _rig_file(tmp_path, "0 MB")
    out = tmp_path / "out"
    out.mkdir()
    spill = tmp_path / "spill"
    py, cli = sys.executable, "-m rig.cli"
    script = textwrap.dedent(f"""
        set -u
        mount -t tmpfs -o size=3m tmpfs /mnt
        {py} {cli} run {HEAT_SOAK} --rig {rig} --sensor 0083 --yes --runs-dir /mnt/runs \\
            --set temperature=35degC --set soak=2h 2> {out}/run.err
        echo $? > {out}/run.rc
        cp -r /mnt/runs {out}/failed
        mount -o remount,size=40m /mnt
        {py} {cli} resume /mnt/runs/2* --yes 2> {out}/resume.err
        echo $? > {out}/resume.rc
        cp -r /mnt/runs {out}/resumed
    """)
    subprocess.run(["unshare", "-rm", "sh", "-c", script], cwd=REPO_ROOT, check=True, timeout=600,
                   env={**os.environ, SPILL_ENV: str(spill)})
    stderr = (out / "run.err").read_text()
    assert (out / "run.rc").read_text().strip() == "1", stderr[-3000:]
    (failed,) = (out / "failed").glob("2*")
    _check_failed_safely(failed, stderr, "disk full")
    assert not (failed / ".space-reserve").exists()  # given back to the teardown, not left behind
    assert (out / "resume.rc").read_text().strip() == "0", (out / "resume.err").read_text()[-3000:]
    (resumed,) = (out / "resumed").glob("2*")
    assert [e for e in _events(resumed) if e.event == "repair" and e.what == "spill_restored"]
    assert _events(resumed)[-1].event == "run_end" and _events(resumed)[-1].status == "completed"


def test_a_run_does_not_start_below_the_free_space_limit(tmp_path):
    rig = _rig_file(tmp_path, "1000000 GB")
    res = _cli("run", str(HEAT_SOAK), "--rig", str(rig), "--sensor", "0083", "--yes", "--runs-dir",
               str(tmp_path / "runs"))
    assert res.returncode == 2
    assert "--runs-dir" in res.stderr and "below the 1e+06 GB the rig file asks a run to keep" in res.stderr
    assert not list((tmp_path / "runs").glob("2*")), "a run directory was made"


def test_the_disk_space_interlock_trips_below_the_limit_with_the_reaction_of_the_rig_file():
    safety = load_rig(DEFAULT_SIM_RIG).safety
    assert safety.min_free_disk == 20e6 and safety.disk_space.reaction == "pause"
    c = interlocks.Conditions(now=0.0, free_disk=19e6, data_dir="runs/x")
    (trip,) = interlocks.check(safety, c)
    assert trip.name == "disk_space" and trip.reaction == "pause"
    assert trip.message == "19 MB free for runs/x, below 20 MB (safety.min_free_disk)"
    c.free_disk = 21e6
    assert interlocks.check(safety, c) == []


def test_a_run_pauses_on_the_interlock_before_the_disk_is_full(tmp_path, monkeypatch):
    """The free space seen by the run drops below the limit after 20 simulated minutes: the unattended
    run pauses (heater kept, as for any pause) and goes on by itself once space is back."""
    from rig.engine import watchers

    free = {"bytes": 10e9}

    def fake_free(path: Path) -> int:
        return int(free["bytes"])

    monkeypatch.setattr(watchers, "free_bytes", fake_free)
    plan = plan_for(tmp_path, """
        procedure: disk
        requires: [imu]
        steps:
          - record: {duration: 40 min, label: noise/a}
    """)

    async def squeeze(engine):
        await engine.clock.sleep(20 * 60)
        free["bytes"] = 5e6
        await engine.clock.sleep(10 * 60)
        free["bytes"] = 10e9

    outcome = go(plan, DEFAULT_SIM_RIG, tmp_path, squeeze)
    assert outcome.status == "completed"
    events = _events(outcome.run_dir)
    trips = [e for e in events if e.event == "interlock" and e.name == "disk_space"]
    assert len(trips) == 1 and trips[0].reaction == "pause" and "5 MB free" in trips[0].message
    assert [e for e in events if e.event == "pause"] and [e for e in events if e.event == "continue"]
    assert [e for e in events if e.event == "interlock_clear" and e.name == "disk_space"]


def test_the_journal_keeps_what_the_disk_refused_and_spills_it_at_close(tmp_path, monkeypatch):
    """Unit level: a journal whose writes fail keeps every line in order (none raises), tells the
    storage once, and close() spills the lines to the spill folder."""
    from drivers.clock import RealClock
    from rig.engine import journal as journal_mod

    monkeypatch.setenv(SPILL_ENV, str(tmp_path / "spill"))
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    storage = Storage(run_dir, "run-1", reserve_bytes=0)
    told: list[str] = []
    storage.on_failure(told.append)
    j = journal_mod.Journal(run_dir / "journal.jsonl", RealClock(), fsync=False, storage=storage)
    j.write("error", message="first")
    real_write = os.write

    def refuse(fd, data):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(journal_mod.os, "write", refuse)
    j.write("error", message="second")
    j.write("error", message="third")
    assert len(told) == 1 and told[0].startswith("disk full: cannot write ")
    monkeypatch.setattr(journal_mod.os, "write", real_write)
    monkeypatch.setattr(journal_mod.JournalFile, "_drain", lambda self: None)  # the disk stays full
    j.close()
    assert [e.message for e in read_journal(run_dir)] == ["first"]
    spilled = (tmp_path / "spill" / "run-1" / "journal.jsonl").read_text().splitlines()
    assert [json.loads(x)["message"] for x in spilled] == ["second", "third"]
    assert j.file.spilled is not None and j.file.spilled[1] == 2
