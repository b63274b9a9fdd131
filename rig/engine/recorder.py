"""The recorder: IMU frames into an SDS archive of raw int32 counts (STEIM2), in short appended chunks.

Sample times come from the frame counter and validity time (see :mod:`rig.engine.timebase`).
Consecutive counters make one contiguous trace across chunks (each chunk starts exactly where the
previous one ended), so ObsPy reads the archive back as contiguous traces; a counter gap
(dropped frames) becomes a gap in the data. Files are split at UTC midnight as SDS requires.
A crash loses at most the samples not yet flushed (one chunk), or with a tail
(``recording.tail``, :mod:`rig.engine.sample_tail`) those taken since the last tail write.

A flush encodes every channel's chunk first, then appends the records of all channels in the
order their data end, each record one ``write`` call, and only then fsyncs the files: a kill at
any point leaves the channels ending within one record of each other (``rig resume`` trims the
rest, :mod:`rig.engine.repair`). Every record carries a blockette 1001 timing quality from the
time-base fit (:func:`rig.engine.timebase.timing_quality`) and, when the fit is good, the
"clock locked" bit of the I/O and clock flags.
"""

from __future__ import annotations

import asyncio
import logging
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from drivers.base import CHANNELS, FrameBatch
from drivers.clock import Clock, ManualClock
from drivers.frame_accounting import CounterTracker
from drivers.virtual_time import offload
from rig.engine.sample_tail import TAIL_NAME, TailContents, TailFile, TailState, batch_block, state_block
from rig.engine.sds_records import (
    CLOCK_FLAGS_BYTE,
    CLOCK_LOCKED,
    RECORD_LENGTH,
    sds_path,
    steim2_records,
    write_fully,
)
from rig.engine.storage import Storage, StorageFailure, describe
from rig.engine.timebase import LOCKED_RESIDUAL_S, TimeBase, TimeBaseState, Unwrapper, timing_quality
from rig.names import check_name

log = logging.getLogger(__name__)


class _Pending(NamedTuple):
    """A batch taken and not yet written, with the time base of its IMU epoch."""

    tb: TimeBase
    counter: np.ndarray
    ticks: np.ndarray
    counts: np.ndarray
    candidate: float  # the batch's own offset candidate
    epoch: int


@dataclass
class RecorderStats:
    """What the recorder has seen and written."""

    frames: int = 0
    written: int = 0
    dropped: int = 0  # frames that never arrived (drivers.frame_accounting: the run's count of record)
    missing: int = 0  # all frames absent from the data: dropped plus corrupted ones that left a counter gap
    corrupted: int = 0
    gaps: int = 0
    epochs: int = 0
    last_arrival: float | None = None
    last_temperatures: list[float] = field(default_factory=list)
    last_counts: list[float] = field(default_factory=list)  # mean counts of the newest batch, per channel


def station_code(serial: str) -> str:
    """SEED station code of a unit: 'I' + serial (at most 5 characters)."""
    return ("I" + serial)[:5]


class Recorder:
    """Buffers decoded frames and appends them to the run's SDS archive."""

    def __init__(
        self,
        data_dir: str | Path,
        clock: Clock,
        *,
        station: str,
        network: str = "XX",
        location: str = "00",
        sample_rate: float = 100.0,
        chunk_s: float = 10.0,
        fsync: bool = True,
        storage: Storage | None = None,
        tail_s: float | None = None,
    ) -> None:
        # the codes are folder and file names of the archive (sds_path): one with a '/' would write
        # outside it
        for what, code in (("network", network), ("station", station), ("location", location)):
            if code:
                check_name(code, f"SEED {what} code")
        self.root = Path(data_dir)
        self.root.mkdir(parents=True, exist_ok=True)
        self.storage = storage
        self._out = self.root  # where records go: the archive, or the spill folder once it refuses them
        self._sizes: dict[Path, int | None] = {}  # files a flush appends to, their sizes before it
        self.spilled: Path | None = None  # where close() put the samples the archive refused
        self.clock = clock
        self.network, self.station, self.location = network, station, location
        self.sample_rate = float(sample_rate)
        self.chunk_s = chunk_s
        self.fsync = fsync
        self.stats = RecorderStats()
        self._frame_account = CounterTracker()
        self._timebase = TimeBase()
        self._unwrap_counter = Unwrapper()
        self._unwrap_ticks = Unwrapper()
        # one entry per batch; each batch keeps the time base of its epoch
        self._pending: list[_Pending] = []
        self._last_raw: int | None = None
        self._last_ticks: int | None = None  # ticks of the newest frame taken in (this epoch)
        self._written_counter: int | None = None  # last counter written
        self._written_end: float | None = None  # time just after the last written sample
        self._written_tb: TimeBase | None = None  # time base of the last written samples
        self._last_flush = clock.now()
        self._lock = asyncio.Lock()
        # the tail file: batches taken since the last chunk, at most tail_s apart (None: no tail)
        self.tail_s = tail_s
        self._tail = TailFile(self.root / TAIL_NAME, fsync=fsync) if tail_s is not None else None
        self._tail_state = state_block(self._state())  # what the file starts with until the next chunk
        self._tailed = 0  # pending batches already in the tail file
        self._last_tail = clock.now()

    # ------------------------------------------------------------------ intake (fast, on the loop)
    def add(self, batch: FrameBatch) -> None:
        """Take a batch of frames (no I/O here)."""
        n = len(batch)
        self.stats.corrupted += batch.corrupted
        self._frame_account.update(batch.counter, batch.corrupted)
        self.stats.dropped, self.stats.missing = self._frame_account.dropped, self._frame_account.missing
        if n == 0:
            return
        first_raw = int(batch.counter[0])
        if self._last_raw is not None and 0 < self._last_raw - first_raw < 2**31:
            # backwards by less than half the range: the IMU restarted (power cycle), not a wrap
            self._new_epoch()
        self._last_raw = int(batch.counter[-1])
        counter = self._unwrap_counter(batch.counter)
        ticks = self._unwrap_ticks(batch.validity_ticks)
        self._last_ticks = int(ticks[-1])
        candidate = self._timebase.observe(ticks, batch.host_time)
        assert candidate is not None  # n > 0
        counts = np.asarray(batch.counts, dtype=np.int32)
        self._pending.append(_Pending(self._timebase, counter, ticks, counts, candidate, self.stats.epochs))
        self.stats.frames += n
        self.stats.last_arrival = float(batch.host_time[-1])
        # for live displays (the TUI's traces): cheap, one mean per channel per batch
        self.stats.last_counts = (counts.sum(axis=0, dtype=np.int64) / n).tolist()
        if batch.temperatures is not None and len(batch.temperatures):
            self.stats.last_temperatures = np.asarray(batch.temperatures[-1], dtype=np.float64).tolist()

    def latest_time(self) -> float | None:
        """Clock time of the newest frame taken in (None before the first of this epoch)."""
        if self._last_ticks is None or not self._timebase.ready:
            return None
        return float(self._timebase.times(np.array([self._last_ticks]))[0])

    def _new_epoch(self) -> None:
        # The IMU restarted: later frames get a new time base; buffered ones keep theirs.
        self._timebase = TimeBase()
        self._unwrap_counter = Unwrapper()
        self._unwrap_ticks = Unwrapper()
        self._last_ticks = None
        self.stats.epochs += 1

    # ------------------------------------------------------------------ the tail
    def _state(self) -> TailState:
        """The recorder as a tail file's state block records it: what is written, and the time base."""
        return TailState(network=self.network, station=self.station, location=self.location,
                         sample_rate=self.sample_rate, written_counter=self._written_counter,
                         written_end=self._written_end, epoch=self.stats.epochs, timebase=self._timebase.state())

    def tail_due(self) -> bool:
        """True when batches wait that the tail file has not got, and ``tail_s`` has passed since its last write."""
        return (self._tail is not None and self.tail_s is not None and len(self._pending) > self._tailed
                and self.clock.now() - self._last_tail >= self.tail_s)

    def _untailed_blocks(self, pending: list[_Pending], since: int) -> bytes:
        return b"".join(batch_block(p.epoch, p.candidate, p.counter, p.ticks, p.counts) for p in pending[since:])

    async def write_tail(self) -> None:
        """Append the batches taken since the tail's last write to it (skipped while a chunk is written:
        the chunk replaces the file when it is done)."""
        if self._tail is None or self._lock.locked():
            return
        async with self._lock:
            data = (b"" if self._tail.path.exists() else self._tail_state) + self._untailed_blocks(
                self._pending, self._tailed)
            self._tailed = len(self._pending)
            self._last_tail = self.clock.now()
            await offload(self._tail.append, data)

    # ------------------------------------------------------------------ output
    def due(self) -> bool:
        """True when a chunk's worth of clock time has passed since the last flush."""
        return self.clock.now() - self._last_flush >= self.chunk_s

    async def flush(self) -> int:
        """Write everything buffered so far (in a worker thread); returns samples written.

        The buffer is taken on the event loop, so frames added while the thread writes wait for the
        next flush instead of racing with it; and a cancelled caller still waits for the write to end,
        so two writes never interleave in one file. A write the disk refuses is rolled back (files cut
        to their sizes before it) and its frames go back to the buffer, nothing lost: with a storage,
        :class:`~rig.engine.storage.StorageFailure` is raised after the storage was told.
        """
        async with self._lock:
            self._last_flush = self.clock.now()
            taken, self._pending = self._pending, []  # every batch's time base has seen its frames
            if not taken:
                return 0
            # the tail gets every batch of the chunk first: a kill while the chunk is written leaves
            # them all there; and the time base as it is now, having seen exactly these batches
            timebase, epoch = self._timebase.state(), self.stats.epochs
            if self._tail is not None:
                first = b"" if self._tail.path.exists() else self._tail_state
                await offload(self._tail.append, first + self._untailed_blocks(taken, self._tailed))
            self._tailed = 0
            while True:
                job = asyncio.ensure_future(offload(self._write_pending, taken))
                try:
                    written = await asyncio.shield(job)
                except asyncio.CancelledError:
                    try:
                        await job
                    except OSError:
                        self._restore(taken)
                    else:
                        await self._new_tail(timebase, epoch)
                    raise
                except OSError as exc:
                    if self.storage is None:
                        self._restore(taken)
                        raise
                    if self.storage.failed(exc):  # the reserve was released: once more
                        continue
                    self._restore(taken)
                    raise StorageFailure(describe(exc)) from exc
                await self._new_tail(timebase, epoch)
                return written

    def _restore(self, taken: list[_Pending]) -> None:
        # a refused chunk: its batches wait for the next one; the tail file still has all of them
        self._pending[:0] = taken
        self._tailed = len(taken)

    async def _new_tail(self, timebase: TimeBaseState, epoch: int) -> None:
        """After a chunk: the tail file starts again from what is written now (and the batches taken meanwhile)."""
        if self._tail is None:
            return
        state = self._state().model_copy(update={"timebase": timebase, "epoch": epoch})
        self._tail_state = state_block(state)
        data = self._tail_state + self._untailed_blocks(self._pending, 0)
        self._tailed = len(self._pending)
        self._last_tail = self.clock.now()
        await offload(self._tail.replace, data)

    def _write_pending(self, pending: list[_Pending]) -> int:
        # all or nothing: a failure anywhere cuts the files back and restores the trace state
        state = (self._written_counter, self._written_end, self._written_tb, self.stats.gaps)
        self._sizes = {}
        try:
            written = 0
            i = 0
            while i < len(pending):
                tb = pending[i].tb
                j = i
                while j < len(pending) and pending[j].tb is tb:
                    j += 1
                written += self._write_epoch(tb, pending[i:j])
                i = j
        except OSError:
            self._written_counter, self._written_end, self._written_tb, self.stats.gaps = state
            self._roll_back()
            raise
        self.stats.written += written
        return written

    def _roll_back(self) -> None:
        for path, size in self._sizes.items():
            try:
                if size is None:
                    path.unlink(missing_ok=True)
                else:
                    os.truncate(path, size)
            except OSError as exc:  # a read-only or failing disk: resume's repair trims what is torn
                log.error("cannot roll back %s to %s bytes: %s", path, size, exc)

    def _write_epoch(self, tb: TimeBase, pending: list[_Pending]) -> int:
        if tb is not self._written_tb:
            # a new IMU epoch: its counter starts afresh, so nothing continues across
            if self._written_tb is not None:
                self.stats.gaps += 1
            self._written_tb, self._written_counter = tb, None
        counter = np.concatenate([p.counter for p in pending])
        ticks = np.concatenate([p.ticks for p in pending])
        counts = np.concatenate([p.counts for p in pending])
        # how far this chunk's own frames sit above the fitted lower envelope, or the envelope's own
        # uncertainty where the chunk holds the minimum
        fit = max(min(p.candidate for p in pending) - tb.offset, tb.spread)
        breaks = np.flatnonzero(np.diff(counter) != 1) + 1
        written = 0
        for lo, hi in zip(np.r_[0, breaks], np.r_[breaks, len(counter)], strict=True):
            first = int(counter[lo])
            if self._continues(first):
                assert self._written_end is not None
                start = self._written_end
            else:
                if self._written_counter is not None:
                    self.stats.gaps += 1
                start = float(tb.times(ticks[lo : lo + 1])[0])
            # samples continuing a trace keep its times: their error is the distance to today's fit
            residual = abs(start - float(tb.times(ticks[lo : lo + 1])[0])) + fit
            self._write_run(start, counts[lo:hi], residual)
            self._written_counter = int(counter[hi - 1])
            self._written_end = start + (hi - lo) / self.sample_rate
            written += hi - lo
        return written

    def _write_run(self, start: float, counts: np.ndarray, residual: float) -> None:
        # split at UTC midnight: SDS keeps one file per channel and day
        t, data = start, counts
        while len(data):
            day_end = (np.floor(t / 86400.0) + 1) * 86400.0
            n_today = int(np.ceil((day_end - t) * self.sample_rate - 1e-9))
            self._append_together(t, data[:n_today], residual)
            t, data = t + n_today / self.sample_rate, data[n_today:]

    def _append_together(self, t0: float, block: np.ndarray, residual: float) -> None:
        """Append one day's block of all channels so that a kill leaves them ending within one record."""
        quality, locked = timing_quality(residual), residual <= LOCKED_RESIDUAL_S
        order: list[tuple[float, int, int]] = []  # (end of the record's data, channel, record)
        records: list[list[bytes]] = []
        for i, cha in enumerate(CHANNELS):
            header: dict[str, str | float] = {"network": self.network, "station": self.station,
                                              "location": self.location, "channel": cha,
                                              "sampling_rate": self.sample_rate}
            recs, npts = steim2_records(header, t0, block[:, i], quality, locked)
            ends = t0 + np.cumsum(npts) / self.sample_rate
            order += [(float(e), i, k) for k, e in enumerate(ends)]
            records.append(recs)
        order.sort()
        files = []
        paths: list[Path] = []
        path = self._out
        try:
            for cha in CHANNELS:
                path = sds_path(self._out, self.network, self.station, self.location, cha, t0)
                paths.append(path)
                if path not in self._sizes:
                    self._sizes[path] = path.stat().st_size if path.exists() else None
                path.parent.mkdir(parents=True, exist_ok=True)
                files.append(open(path, "ab", buffering=0))  # noqa: SIM115 - six at once, closed below
            # unbuffered: each record reaches the OS in this order, whatever the process dies of
            for _, i, k in order:
                path = paths[i]
                write_fully(files[i], records[i][k])
            if self.fsync:
                for fh in files:
                    path = Path(fh.name)
                    os.fsync(fh.fileno())
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror or str(exc), str(exc.filename or path)) from exc
        finally:
            for fh in files:
                fh.close()

    async def close(self) -> None:
        """Write what is left; what the archive refuses goes to the storage's spill folder instead
        (it continues the archive's traces: ``rig resume`` appends it). The tail file goes once
        everything is written somewhere."""
        try:
            await self.flush()
        except StorageFailure:
            assert self.storage is not None
            self._out = self.storage.spill / "data"
            try:
                await self.flush()
            except (StorageFailure, OSError) as exc:
                lost = sum(len(p.counter) for p in self._pending)
                log.error("%d frames could not be written anywhere: %s", lost, exc)
                raise StorageFailure(f"{lost} frames could not be written anywhere: {exc}") from exc
            self.spilled = self._out
            self._drop_tail()
            raise StorageFailure(f"the archive refused the last samples; they are in {self._out}") from None
        self._drop_tail()

    def _drop_tail(self) -> None:
        if self._tail is not None:
            self._tail.remove()

    # ------------------------------------------------------------------ after a kill
    @classmethod
    def from_tail(cls, data_dir: Path, tail: TailContents) -> Recorder:
        """A recorder in the state a dead process's tail file recorded, its batches taken and not yet
        written: :meth:`write_now` writes the records that process's next chunk would have written."""
        st = tail.state
        rec = cls(data_dir, ManualClock(), station=st.station, network=st.network, location=st.location,
                  sample_rate=st.sample_rate, fsync=True)
        timebases = {st.epoch: TimeBase(st.timebase)}
        rec._written_counter, rec._written_end = st.written_counter, st.written_end
        rec._written_tb = timebases[st.epoch] if st.written_counter is not None else None
        for b in tail.batches:
            tb = timebases.setdefault(b.epoch, TimeBase())
            tb.observe_candidate(b.candidate, len(b.counter))
            rec._pending.append(_Pending(tb, b.counter, b.ticks, b.counts, b.candidate, b.epoch))
        return rec

    def pending_start(self) -> float | None:
        """Where the first batch not yet written would start in the archive (None: nothing pending)."""
        if not self._pending:
            return None
        p = self._pending[0]
        if p.tb is self._written_tb and self._continues(int(p.counter[0])):
            assert self._written_end is not None
            return self._written_end
        return float(p.tb.times(p.ticks[:1])[0])

    def _continues(self, first: int) -> bool:
        """Does a run of frames starting at counter ``first`` continue the written trace?"""
        return self._written_counter is not None and first == self._written_counter + 1 and bool(self._written_end)

    @property
    def written_end(self) -> float | None:
        """Time just after the last sample written (None before the first)."""
        return self._written_end

    def write_now(self) -> int:
        """Write every pending batch, here and now (no event loop); returns the samples written."""
        taken, self._pending = self._pending, []
        return self._write_pending(taken)


# the archive's layout, importable from here as before
__all__ = ["CLOCK_FLAGS_BYTE", "CLOCK_LOCKED", "RECORD_LENGTH", "Recorder", "RecorderStats", "sds_path", "station_code"]
