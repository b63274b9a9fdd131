"""The recorder's tail file: the frames taken since the last chunk, appended raw so that a kill loses none.

Writing miniSEED costs about a millisecond per ObsPy call whatever the chunk's length, so the
simulated rig writes its archive in 5-minute chunks. Between chunks the recorder appends every batch
of frames it takes (at most every ``recording.tail``) to ``data/.tail``: counter, ticks, counts and
the batch's time-base candidate, a few dozen microseconds a batch. ``rig resume`` turns what a dead
process left there into the records its next chunk would have written
(:func:`rig.engine.repair.recover_tail`), so the archive ends where the recorder's intake ended.

The file is a sequence of blocks, each ``MAGIC, kind, length, crc32, payload``: one ``S`` block
first, the recorder's state after its last chunk (what it had written, and its time base then),
then one ``B`` block per batch. After each chunk the file is replaced (written aside, then renamed)
by a new state block and the batches taken meanwhile, so a kill leaves the old file or the new
one, never neither. A block cut short by a kill fails its length or checksum and ends the reading.
The name starts with '.', so the archive's readers and its repair pass it by.
"""

from __future__ import annotations

import logging
import os
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import BaseModel

from rig.engine.timebase import TimeBaseState

log = logging.getLogger(__name__)

TAIL_NAME = ".tail"
MAGIC = b"SXTL"
_HEAD = struct.Struct("<4scII")  # magic, kind, payload length, crc32 of the payload
_BATCH = struct.Struct("<qqd")  # epoch, frames, candidate
CHANNELS_N = 6


class TailState(BaseModel):
    """The recorder after its last chunk: where its archive's traces end and what its time base knew."""

    network: str
    station: str
    location: str
    sample_rate: float
    written_counter: int | None = None  # the last counter written (None: nothing written by this process)
    written_end: float | None = None  # time just after the last written sample
    epoch: int = 0  # the IMU epoch (power cycle) the time base belongs to
    timebase: TimeBaseState = TimeBaseState()


@dataclass(frozen=True)
class TailBatch:
    """One batch of frames as the recorder took it (counter and ticks unwrapped)."""

    epoch: int
    candidate: float
    counter: np.ndarray  # int64
    ticks: np.ndarray  # int64
    counts: np.ndarray  # int32, (n, 6)


@dataclass(frozen=True)
class TailContents:
    """What a tail file holds: the state, the batches after it, and the bytes of a torn last block."""

    state: TailState
    batches: list[TailBatch]
    torn_bytes: int


def _block(kind: bytes, payload: bytes) -> bytes:
    return _HEAD.pack(MAGIC, kind, len(payload), zlib.crc32(payload)) + payload


def state_block(state: TailState) -> bytes:
    """The ``S`` block of ``state``."""
    return _block(b"S", state.model_dump_json().encode())


def batch_block(epoch: int, candidate: float, counter: np.ndarray, ticks: np.ndarray, counts: np.ndarray) -> bytes:
    """The ``B`` block of one batch."""
    n = len(counter)
    payload = b"".join((_BATCH.pack(epoch, n, candidate), np.asarray(counter, "<i8").tobytes(),
                        np.asarray(ticks, "<i8").tobytes(), np.asarray(counts, "<i4").tobytes()))
    return _block(b"B", payload)


def _batch(payload: bytes) -> TailBatch:
    epoch, n, candidate = _BATCH.unpack_from(payload)
    at = _BATCH.size
    counter = np.frombuffer(payload, "<i8", n, at).astype(np.int64)
    ticks = np.frombuffer(payload, "<i8", n, at + 8 * n).astype(np.int64)
    counts = np.frombuffer(payload, "<i4", n * CHANNELS_N, at + 16 * n).astype(np.int32).reshape(n, CHANNELS_N)
    return TailBatch(int(epoch), float(candidate), counter, ticks, counts)


def read_tail(path: Path) -> TailContents | None:
    """The tail file's state and batches, up to its first block that is not whole; None without a
    file or without a whole state block."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return None
    state: TailState | None = None
    batches: list[TailBatch] = []
    at = 0
    while at + _HEAD.size <= len(data):
        magic, kind, length, crc = _HEAD.unpack_from(data, at)
        payload = data[at + _HEAD.size: at + _HEAD.size + length]
        if magic != MAGIC or len(payload) != length or zlib.crc32(payload) != crc:
            break
        if kind == b"S" and state is None:
            state = TailState.model_validate_json(payload)
        elif kind == b"B" and state is not None:
            batches.append(_batch(payload))
        else:
            break
        at += _HEAD.size + length
    if state is None:
        return None
    return TailContents(state, batches, len(data) - at)


class TailFile:
    """Appends blocks to the tail file, and replaces it after a chunk.

    A write the disk refuses is logged and the file left alone until the next chunk replaces it: the
    frames are still in the recorder's memory and go to the archive with that chunk, and a full
    disk is the archive's story (:mod:`rig.engine.storage`).
    """

    def __init__(self, path: Path, *, fsync: bool) -> None:
        self.path = path
        self.fsync = fsync
        self.usable = True  # False after a refused write, until the next replace

    def _write(self, path: Path, data: bytes, mode: str) -> None:
        with open(path, mode, buffering=0) as fh:
            view = memoryview(data)
            while view:  # an unbuffered write may be short; the rest follows
                n = fh.write(view)
                if not n:
                    raise OSError("the file system accepted no bytes")
                view = view[n:]
            if self.fsync:
                os.fsync(fh.fileno())

    def append(self, data: bytes) -> None:
        """Append whole blocks (one ``write``: a kill cuts at most the last block short)."""
        if not self.usable or not data:
            return
        try:
            self._write(self.path, data, "ab")
        except OSError as exc:
            self.usable = False
            log.warning("recorder tail %s not written (%s): the frames since the last chunk are in memory only",
                        self.path, exc)

    def replace(self, data: bytes) -> None:
        """Make ``data`` the whole file: written beside it, then renamed over it."""
        aside = self.path.with_name(self.path.name + ".new")
        try:
            self._write(aside, data, "wb")
            os.replace(aside, self.path)
            self.usable = True
        except OSError as exc:
            self.usable = False
            log.warning("recorder tail %s not replaced (%s)", self.path, exc)

    def remove(self) -> None:
        """The archive holds everything: no tail."""
        for p in (self.path, self.path.with_name(self.path.name + ".new")):
            try:
                p.unlink(missing_ok=True)
            except OSError as exc:
                log.warning("cannot remove %s: %s", p, exc)
