"""The recorder's tail file: a killed recorder loses none of the frames it had taken.

A recorder with long chunks (the simulated rig's 5 minutes) appends every batch to ``data/.tail``;
the repair before a resume writes them into the archive as the chunk the dead process would have
written next. Each test compares the repaired archive with that of a recorder that lived to write
the same chunk: byte for byte.
"""

from __future__ import annotations

import asyncio
import shutil

import numpy as np
import pytest

from drivers.base import CHANNELS
from drivers.clock import ManualClock
from rig.engine.recorder import Recorder
from rig.engine.repair import repair_archive
from rig.engine.sample_tail import TAIL_NAME, read_tail
from tests.test_recorder import Killed, dying_open, noisy_frames

T_PU = 1_765_000_000.0
BATCH = 100  # frames per batch: 1 s at 100 Hz


def _archive(root) -> dict[str, bytes]:
    return {f.relative_to(root).as_posix(): f.read_bytes()
            for f in sorted(root.rglob("*")) if f.is_file() and not f.name.startswith(".")}


async def _feed(rec: Recorder, clock: ManualClock, batches, *, chunk_every: int) -> None:
    """As the record loop does: a chunk every ``chunk_every`` batches, the tail between them."""
    for i, b in enumerate(batches, 1):
        clock.advance(1.0)
        rec.add(b)
        if i % chunk_every == 0:
            await rec.flush()
        elif rec.tail_due():
            await rec.write_tail()


def _reference(tmp_path, batches, *, chunk_every: int, chunks_until: int | None = None) -> dict[str, bytes]:
    """The archive of a recorder that wrote every batch: chunks as above (up to batch ``chunks_until``),
    and one last chunk at the end."""
    root = tmp_path / "reference"
    clock = ManualClock(start=T_PU)
    rec = Recorder(root, clock, station="I0083", chunk_s=1e9, fsync=False)
    until = len(batches) if chunks_until is None else chunks_until

    async def go() -> None:
        await _feed(rec, clock, batches[:until], chunk_every=chunk_every)
        await _feed(rec, clock, batches[until:], chunk_every=len(batches) + 1)
        await rec.flush()

    asyncio.run(go())
    return _archive(root)


def _killed(tmp_path, batches, *, chunk_every: int, tail_s: float | None) -> Recorder:
    """A recorder that took ``batches`` and died (never closed)."""
    clock = ManualClock(start=T_PU)
    rec = Recorder(tmp_path / "data", clock, station="I0083", chunk_s=1e9, fsync=False, tail_s=tail_s)
    asyncio.run(_feed(rec, clock, batches, chunk_every=chunk_every))
    return rec


@pytest.mark.parametrize("taken_after_chunk", [1, 7, 29])
def test_a_killed_recorder_loses_no_frame_it_had_taken(tmp_path, taken_after_chunk):
    batches = noisy_frames(BATCH * (60 + taken_after_chunk), T_PU, seed=taken_after_chunk, per_batch=BATCH)
    _killed(tmp_path, batches, chunk_every=30, tail_s=1.0)
    assert (tmp_path / "data" / TAIL_NAME).exists()
    repairs = repair_archive(tmp_path / "data", tmp_path)

    assert _archive(tmp_path / "data") == _reference(tmp_path, batches, chunk_every=30)
    (tail,) = [r for r in repairs if r["what"] == "recorder_tail"]
    assert tail["samples_recovered"] == BATCH * taken_after_chunk and tail["records_replaced"] == 0
    # the frames carry the 1 ms delivery delay of noisy_frames in their fitted times
    assert tail["recovered_until"] == pytest.approx(T_PU + 0.001 + len(batches) * BATCH / 100.0, abs=1e-6)
    assert not (tmp_path / "data" / TAIL_NAME).exists()
    assert [r["what"] for r in repair_archive(tmp_path / "data", tmp_path)] == []  # once is enough


def test_without_a_tail_the_frames_since_the_last_chunk_are_lost(tmp_path):
    """What the simulated rig did before: 5-minute chunks, and a kill lost up to 5 minutes."""
    batches = noisy_frames(BATCH * 37, T_PU, seed=3, per_batch=BATCH)
    _killed(tmp_path, batches, chunk_every=30, tail_s=None)
    assert not (tmp_path / "data" / TAIL_NAME).exists()
    assert repair_archive(tmp_path / "data", tmp_path) == []
    assert _archive(tmp_path / "data") == _reference(tmp_path, batches[:30], chunk_every=30)


@pytest.mark.parametrize("records_before_kill", [0, 5, 23])
def test_a_kill_in_the_middle_of_a_chunk_is_repaired_whole(tmp_path, monkeypatch, records_before_kill):
    """Killed while the chunk's records go out (some written, one torn): the chunk is written again, whole."""
    import rig.engine.recorder as recorder_module

    batches = noisy_frames(BATCH * 45, T_PU, seed=records_before_kill, per_batch=BATCH)
    clock = ManualClock(start=T_PU)
    rec = Recorder(tmp_path / "data", clock, station="I0083", chunk_s=1e9, fsync=False, tail_s=1.0)

    async def go() -> None:
        await _feed(rec, clock, batches[:30], chunk_every=10)
        for b in batches[30:]:
            clock.advance(1.0)
            rec.add(b)  # taken, never in the tail on its own: the chunk puts it there first
        monkeypatch.setattr(recorder_module, "open", dying_open({"records": records_before_kill}), raising=False)
        with pytest.raises(Killed):
            await rec.flush()

    asyncio.run(go())
    monkeypatch.undo()
    repairs = repair_archive(tmp_path / "data", tmp_path)

    assert _archive(tmp_path / "data") == _reference(tmp_path, batches, chunk_every=10, chunks_until=30)
    (tail,) = [r for r in repairs if r["what"] == "recorder_tail"]
    assert tail["samples_recovered"] == BATCH * 15
    assert tail["records_replaced"] == records_before_kill  # the torn one was cut before


def test_a_torn_last_block_costs_only_its_own_batch(tmp_path):
    batches = noisy_frames(BATCH * 14, T_PU, seed=5, per_batch=BATCH)
    _killed(tmp_path, batches, chunk_every=10, tail_s=1.0)
    path = tmp_path / "data" / TAIL_NAME
    size = path.stat().st_size
    with open(path, "r+b") as fh:
        fh.truncate(size - 1000)  # the kill cut the last batch's block short
    assert len(read_tail(path).batches) == 3
    repairs = repair_archive(tmp_path / "data", tmp_path)
    assert _archive(tmp_path / "data") == _reference(tmp_path, batches[:13], chunk_every=10)
    (tail,) = [r for r in repairs if r["what"] == "recorder_tail"]
    assert tail["bytes"] > 0 and tail["samples_recovered"] == 3 * BATCH


def test_a_closed_recorder_leaves_no_tail(tmp_path):
    clock = ManualClock(start=T_PU)
    rec = Recorder(tmp_path, clock, station="I0083", chunk_s=1e9, fsync=False, tail_s=1.0)

    async def go() -> None:
        await _feed(rec, clock, noisy_frames(BATCH * 12, T_PU, seed=1, per_batch=BATCH), chunk_every=5)
        await rec.close()

    asyncio.run(go())
    assert not (tmp_path / TAIL_NAME).exists() and not list(tmp_path.glob(".tail*"))
    assert rec.stats.written == BATCH * 12


def test_the_tail_survives_a_copy_taken_at_any_batch(tmp_path):
    """A kill can come after any batch: a copy of the data folder then repairs to everything taken."""
    batches = noisy_frames(BATCH * 26, T_PU, seed=8, per_batch=BATCH)
    clock = ManualClock(start=T_PU)
    live = tmp_path / "live"
    rec = Recorder(live, clock, station="I0083", chunk_s=1e9, fsync=False, tail_s=1.0)

    async def go() -> None:
        for i, b in enumerate(batches, 1):
            clock.advance(1.0)
            rec.add(b)
            if i % 10 == 0:
                await rec.flush()
            elif rec.tail_due():
                await rec.write_tail()
            if i in kills:
                shutil.copytree(live, tmp_path / f"kill-{i}")

    kills = (3, 10, 11, 19, 26)
    asyncio.run(go())
    for i in kills:
        repair_archive(tmp_path / f"kill-{i}")
        assert _archive(tmp_path / f"kill-{i}") == _reference(tmp_path / f"ref-{i}", batches[:i], chunk_every=10), i
    assert set(CHANNELS) == {p.rsplit("/", 1)[1].split(".")[3] for p in _archive(tmp_path / "kill-26")}
    assert np.isfinite(rec.written_end)
