"""Torn tails: the archive is cut back to whole records, the journal's torn line set aside, both journalled."""

from __future__ import annotations

import asyncio
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import obspy
import pytest

from analysis.io import AnalysisInputError, read_stream
from analysis.mseed_records import check_whole, scan_file
from drivers.base import CHANNELS
from drivers.clock import ManualClock
from drivers.virtual_time import run_virtual
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG, REPO_ROOT, load_rig_doc, load_sensors
from rig.engine import session
from rig.engine.journal import Journal, read_journal
from rig.engine.operator import ScriptedOperator
from rig.engine.recorder import Recorder
from rig.engine.repair import repair_archive, repair_journal
from rig.procedure import load_plan
from tests.recorder_frames import frames

T0 = 1_765_000_000.0


async def arecord(root: Path, counter0: int, n: int, t_pu: float = T0) -> Recorder:
    """Write ``n`` frames from ``counter0`` (one chunk per 1000) as a run's recorder would."""
    rec = Recorder(root, ManualClock(start=t_pu), station="I0083")
    rng = np.random.default_rng(counter0)
    for i, b in enumerate(frames(counter0, n, t_pu, rng)):
        rec.add(b)
        if i % 100 == 99:
            await rec.flush()
    await rec.close()
    return rec


def record(root: Path, counter0: int, n: int, t_pu: float = T0) -> Recorder:
    return asyncio.run(arecord(root, counter0, n, t_pu))


def channel_file(root: Path, cha: str) -> Path:
    return next(root.rglob(f"*.{cha}.D.*"))


def test_torn_record_is_cut_back_and_new_records_append_readably(tmp_path):
    data = tmp_path / "data"
    record(data, 0, 3000)
    hjx, hjy = channel_file(data, "HJX"), channel_file(data, "HJY")
    size = hjx.stat().st_size
    with open(hjx, "r+b") as fh:  # a power loss: the last record half on disk
        fh.truncate(size - 200)
    with open(hjy, "ab") as fh:  # or a tail of zeros (the size grew, the data never came)
        fh.write(b"\0" * 512)
    with pytest.raises(AnalysisInputError, match=rf"HJX.*byte {size - 512} of {size - 200}"):
        read_stream([data], "HJX")
    with pytest.raises(ValueError, match=r"HJY.*byte \d+ .*no valid 512-byte miniSEED record"):
        check_whole(hjy)

    repairs = repair_archive(data, tmp_path)
    tails = {Path(r["file"]).name.split(".")[3]: r for r in repairs if r["what"] == "archive_tail"}
    assert set(tails) == {"HJX", "HJY"}
    assert tails["HJX"]["from_bytes"] == size - 200 and tails["HJX"]["to_bytes"] == size - 512
    assert tails["HJX"]["file"].startswith("data/")
    for cha in CHANNELS:
        check_whole(channel_file(data, cha))
    kept = sum(tr.stats.npts for tr in obspy.read(str(hjx)))
    assert 2000 < kept < 3000  # one record's samples gone

    # the resumed run appends after a gap; everything reads back, nothing skipped
    record(data, 0, 1000, t_pu=T0 + 100.0)
    check_whole(hjx)
    assert sum(tr.stats.npts for tr in obspy.read(str(hjx))) == kept + 1000


def test_channels_left_out_of_step_are_trimmed_to_one_record(tmp_path):
    data = tmp_path / "data"
    record(data, 0, 2000)
    # what the old flush left after a kill between channels: HJX one chunk ahead of the others
    hjx = channel_file(data, "HJX")
    extra = obspy.Trace(np.arange(1000, dtype=np.int32), header={
        "network": "XX", "station": "I0083", "location": "00", "channel": "HJX", "sampling_rate": 100.0,
        "starttime": obspy.UTCDateTime(T0 + 20.0)})
    with open(hjx, "ab") as fh:
        extra.write(fh, format="MSEED", encoding="STEIM2", reclen=512)

    def ends() -> dict[str, float]:
        return {cha: float(scan_file(channel_file(data, cha)).end.max()) for cha in CHANNELS}

    assert ends()["HJX"] - ends()["HJY"] == pytest.approx(10.0)
    repairs = repair_archive(data, tmp_path)
    trims = [r for r in repairs if r["what"] == "archive_trim"]
    assert [Path(r["file"]).name.split(".")[3] for r in trims] == ["HJX"]
    after = ends()
    longest_record = max(float((r.npts / r.rate).max()) for r in map(scan_file, data.rglob("*.D.*")))
    assert max(after.values()) - min(after.values()) < longest_record
    assert trims[0]["samples_dropped"] == 1000  # exactly the records past the others' end
    assert repair_archive(data, tmp_path) == []  # repaired once, whole after


def test_torn_journal_line_is_set_aside_and_the_journal_continues_on_a_fresh_line(tmp_path):
    path = tmp_path / "journal.jsonl"
    clock = ManualClock(start=T0)
    j = Journal(path, clock)
    j.write("segment_start", label="noise/ambient")
    j.close()
    fragment = b'{"ts": 1765000001.0, "utc": "2025-12-06T05:46:41+00:00", "event": "readi'
    with open(path, "ab") as fh:
        fh.write(fragment)

    fix = repair_journal(path)
    assert fix is not None and fix["side_file"] == "journal.torn-1.jsonl" and fix["bytes"] == len(fragment)
    assert (tmp_path / "journal.torn-1.jsonl").read_bytes() == fragment  # never lost
    j = Journal(path, clock)
    j.write("segment_end", label="noise/ambient", closed_by="resume")
    j.close()
    events = [e.event for e in read_journal(path)]
    assert events == ["segment_start", "segment_end"]  # the resume's event is not glued to the fragment

    with open(path, "ab") as fh:  # a second torn line later gets its own side file
        fh.write(b'{"ts"')
    assert repair_journal(path)["side_file"] == "journal.torn-2.jsonl"
    assert repair_journal(path) is None


def test_a_whole_last_line_missing_only_its_newline_is_kept(tmp_path):
    path = tmp_path / "journal.jsonl"
    path.write_bytes(b'{"ts": 1.0, "event": "a"}\n{"ts": 2.0, "event": "b"}')
    fix = repair_journal(path)
    assert fix is not None and "side_file" not in fix
    assert path.read_bytes().endswith(b'"b"}\n')
    assert [e.event for e in read_journal(path)] == ["a", "b"]


def test_rig_analyze_refuses_a_torn_archive_with_file_and_byte(tmp_path):
    data = tmp_path / "data"
    record(data, 0, 3000)
    hjx = channel_file(data, "HJX")
    size = hjx.stat().st_size
    with open(hjx, "r+b") as fh:
        fh.truncate(size - 100)
    res = subprocess.run([sys.executable, "-m", "rig.cli", "analyze", "psd", str(data), "--channel", "HJX",
                          "--scale", "1"], cwd=REPO_ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, res.stderr
    assert hjx.name in res.stderr and f"byte {size - 512}" in res.stderr and "Traceback" not in res.stderr


def test_resume_repairs_before_appending_and_journals_the_repairs(tmp_path, monkeypatch):
    """The resume wiring, without a rig: ``_execute`` (which connects and runs) is replaced by a recorder."""
    proc = tmp_path / "proc.yaml"
    proc.write_text("procedure: torn\nrequires: [imu]\nsteps:\n  - record: 10 s\n  - record: 10 s\n")
    cfg, doc = load_rig_doc(DEFAULT_SIM_RIG)
    plan = load_plan(proc, cfg, rig_doc=doc, sensor=load_sensors(DEFAULT_SENSORS).get("0083"))
    calls: list[dict] = []

    async def fake_execute(**kw):
        calls.append(kw)
        if len(calls) == 1:  # the first run records 20 s from T0, then "dies" mid-step 5 s in
            await arecord(kw["run_dir"] / "data", 0, 2000)
            j = Journal(kw["run_dir"] / "journal.jsonl", kw["clock"])
            j.write("segment_start", label="noise")
            await asyncio.sleep(5.0)  # simulated seconds
            j.write("reading", instrument="multimeter", value=15.0)
            j.close()
            with open(kw["run_dir"] / "journal.jsonl", "ab") as fh:
                fh.write(b'{"ts": 17650')
        return session.RunOutcome(kw["run_id"], kw["run_dir"], "completed")

    monkeypatch.setattr(session, "_execute", fake_execute)
    first = run_virtual(session.start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS,
                                          sensor_serial="0083", runs_dir=tmp_path / "runs",
                                          operator=ScriptedOperator(), start_time=T0))
    run_dir = first.run_dir
    hjz = channel_file(run_dir / "data", "HJZ")
    with open(hjz, "r+b") as fh:
        fh.truncate(hjz.stat().st_size - 300)

    run_virtual(session.resume_run(run_dir, operator=ScriptedOperator()))
    assert len(calls) == 2
    check_whole(hjz)
    events = list(read_journal(run_dir))
    repairs = [e for e in events if e.event == "repair"]
    assert {r.what for r in repairs} >= {"journal_tail", "archive_tail"}
    assert (run_dir / "journal.torn-1.jsonl").read_bytes() == b'{"ts": 17650'
    kinds = [e.event for e in events]
    # the resume's own events follow the repairs on whole lines
    assert kinds.index("resume") > max(i for i, k in enumerate(kinds) if k == "repair")
    assert any(e.event == "segment_end" and getattr(e, "closed_by", None) == "resume" for e in events)
    assert json.loads((run_dir / "journal.jsonl").read_text().splitlines()[-1])["event"] == "resume"


@pytest.mark.parametrize("byteorder", [">", "<"])
@pytest.mark.parametrize("reclen", [256, 4096])
def test_foreign_whole_files_pass_the_check_with_their_record_times(tmp_path, byteorder, reclen):
    """Any record length and byte order ObsPy writes is read as whole, each record's span exact."""
    start = obspy.UTCDateTime(2024, 2, 29, 23, 59, 50.5)
    tr = obspy.Trace(np.random.default_rng(0).integers(-1000, 1000, 20000).astype(np.int32),
                     header={"sampling_rate": 200.0, "starttime": start})
    path = tmp_path / "x.mseed"
    tr.write(str(path), format="MSEED", encoding="STEIM2", reclen=reclen, byteorder=byteorder)
    recs = check_whole(path)
    assert recs.reclen == reclen and int(recs.npts.sum()) == 20000
    assert recs.start[0] == pytest.approx(start.timestamp, abs=1e-6)
    assert recs.end[-1] == pytest.approx(tr.stats.endtime.timestamp + 1 / 200.0, abs=1e-6)
    np.testing.assert_allclose(recs.start[1:], recs.end[:-1], atol=1e-6)  # contiguous records
