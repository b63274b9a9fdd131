"""iXblue STDBIN V3 streaming decoders for the IMU50 (frame layout and encoder: :mod:`drivers.stdbin_frames`).

Decoding never loops per frame in the common case: candidate ``IX`` offsets are found with numpy,
header and checksum are validated for all candidates at once (checksums from one cumulative sum of
the buffer), and accepted frames are sliced out of the buffer run by run.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from drivers.base import CHANNELS
from drivers.stdbin_frames import (
    CHECKSUM_SIZE,
    CHECKSUMMED,
    EXT_RAW_COUNTS_BIT,
    FLOAT_EXT_MASK,
    FLOAT_FRAME_DTYPE,
    FLOAT_NAV_MASK,
    FRAME_SIZE,
    NAV_ACCELERATION_BIT,
    NAV_ROTATION_RATE_BIT,
    NAV_TEMPERATURES_BIT,
    RAW_EXT_MASK,
    RAW_FRAME_DTYPE,
    RAW_NAV_MASK,
    SYNC,
    TICKS_PER_SECOND,
    VERSION,
    encode_float_frames,
    encode_frames,
    header_template,
)


@dataclass
class DecodedFrames:
    """Frames decoded by one ``feed()``: native-endian arrays of equal length, plus damage counts."""

    counter: np.ndarray  # uint32
    validity_ticks: np.ndarray  # uint32
    counts: np.ndarray  # int32 (n, 6)
    temperatures: np.ndarray  # float32 (n, 3)
    corrupted: int = 0  # frames rejected (bad checksum, damaged header, invalid values) in this call
    skipped_bytes: int = 0  # bytes that belonged to no valid frame, in the gaps closed in this call
    invalid: int = 0  # of ``corrupted``: frames whose checksum was good but whose values were not (NaN)

    def __len__(self) -> int:
        return int(self.counter.shape[0])


def _empty() -> DecodedFrames:
    return DecodedFrames(
        np.zeros(0, np.uint32),
        np.zeros(0, np.uint32),
        np.zeros((0, 6), np.int32),
        np.zeros((0, 3), np.float32),
    )


@dataclass
class DecoderStats:
    """Running totals of one decoder."""

    frames: int = 0
    corrupted: int = 0
    skipped_bytes: int = 0
    bytes_in: int = 0
    invalid: int = 0  # frames dropped for NaN/infinite values (counted in ``corrupted`` too)


class _FrameScanner:
    """Finds valid fixed-layout STDBIN frames in a byte stream; the layout-independent machinery.

    Damage accounting: bytes between two accepted frames form a *gap*. A gap closes when the next
    valid frame is accepted; it counts ``max(complete candidates that failed validation, gap // 65)``
    corrupted frames, so a frame damaged anywhere (checksum, masks, size, even the ``IX`` itself)
    counts once, and a frame cut short at a resync counts too when its header survived. Gaps may span
    ``feed()`` calls; the count is reported by the call that closes them, which is also the call that
    shows the matching counter jump, so a driver can tell corrupted frames from dropped ones.
    """

    #: internal working block: bounds memory (the cumulative sum is 4 bytes per input byte) and
    #: keeps the arrays in cache; the per-block Python overhead is negligible at this size
    BLOCK = 1 << 18

    def __init__(self, dtype: np.dtype, nav_mask: int, ext_mask: int) -> None:
        self.dtype = dtype
        self._template = header_template(nav_mask, ext_mask)
        self._tail = b""
        self._gap_bytes = 0  # bytes of the currently open gap seen so far
        self._gap_failed = 0  # failed complete candidates in the open gap
        self.stats = DecoderStats()

    @property
    def pending_bytes(self) -> int:
        """Bytes held back as a possible partial frame."""
        return len(self._tail)

    def reset(self) -> int:
        """Forget the partial tail and the open gap (after a reconnect); returns frames it counts corrupted."""
        lost = self._gap_bytes + len(self._tail)
        corrupted = max(self._gap_failed, lost // FRAME_SIZE)
        self.stats.corrupted += corrupted
        self.stats.skipped_bytes += lost
        self._tail = b""
        self._gap_bytes = 0
        self._gap_failed = 0
        return corrupted

    def scan(self, data: bytes | bytearray | memoryview) -> tuple[np.ndarray, int, int]:
        """Feed bytes; returns (accepted frames as a structured array, corrupted, skipped_bytes)."""
        self.stats.bytes_in += len(data)
        buf = self._tail + bytes(data) if self._tail else bytes(data)
        parts: list[np.ndarray] = []
        corrupted = 0
        skipped = 0
        pos = 0
        # Blocks overlap by one frame so that a frame straddling a block edge is seen whole.
        while True:
            stop = min(len(buf), pos + self.BLOCK)
            frames, c, s, consumed = self._scan_block(buf, pos, stop)
            if frames.size:
                parts.append(frames)
            corrupted += c
            skipped += s
            pos = consumed
            if stop >= len(buf):
                break
        self._tail = buf[pos:]
        out = parts[0] if len(parts) == 1 else (np.concatenate(parts) if parts else np.zeros(0, self.dtype))
        self.stats.frames += out.size
        self.stats.corrupted += corrupted
        self.stats.skipped_bytes += skipped
        return out, corrupted, skipped

    def _scan_block(self, buf: bytes, start: int, stop: int) -> tuple[np.ndarray, int, int, int]:
        """Scan ``buf[start:stop]``; returns frames, corrupted, skipped, and where the next scan starts."""
        b = np.frombuffer(buf, np.uint8, stop - start, start)
        n = b.size
        last_start = n - FRAME_SIZE  # a frame starting after this is incomplete
        if last_start < 0:
            return np.zeros(0, self.dtype), 0, 0, start
        fast = self._fast_path(b, buf, start)
        if fast is not None:
            frames, consumed = fast
            corrupted, skipped = self._close_gap()
            return frames, corrupted, skipped, start + consumed

        # Candidates: "IX" at a position where a whole frame fits.
        cand = np.flatnonzero((b[: last_start + 1] == 0x49) & (b[1 : last_start + 2] == 0x58))
        ok = np.ones(cand.size, dtype=bool)
        tpl = self._template
        for j in range(2, 17):  # version, masks, size: 15 vectorised compares over the candidates
            ok &= b[cand + j] == tpl[j]
        hdr = cand[ok]
        # Checksums of all header-valid candidates from one cumulative sum (uint32 wraps like the sum32).
        csum = np.cumsum(b, dtype=np.uint32)
        summed = csum[hdr + (CHECKSUMMED - 1)] - csum[hdr] + b[hdr]
        tail = b[hdr[:, None] + np.arange(CHECKSUMMED, FRAME_SIZE)].astype(np.uint32)
        stored = (tail[:, 0] << 24) | (tail[:, 1] << 16) | (tail[:, 2] << 8) | tail[:, 3]
        good_mask = summed == stored
        good = hdr[good_mask]
        failed = hdr[~good_mask]
        if good.size > 1 and np.any(np.diff(good) < FRAME_SIZE):
            good = self._non_overlapping(good)

        # Gaps: before the first good frame (continuing any open gap), between good frames, after the last.
        if good.size:
            gap_len = np.diff(good, prepend=-FRAME_SIZE) - FRAME_SIZE
            gap_len[0] = good[0]
            # failed candidates starting inside each gap (those inside an accepted frame are its data)
            gap_start = np.concatenate(([0], good[:-1] + FRAME_SIZE))
            nfail = np.searchsorted(failed, good) - np.searchsorted(failed, gap_start)
            self._gap_bytes += int(gap_len[0])
            self._gap_failed += int(nfail[0])
            corrupted, skipped = self._close_gap()
            corrupted += int(np.maximum(nfail[1:], gap_len[1:] // FRAME_SIZE).sum())
            skipped += int(gap_len[1:].sum())
            end = int(good[-1]) + FRAME_SIZE
        else:
            corrupted = skipped = end = 0
        # Keep from where an incomplete frame could start; the bytes before it join the open gap
        # (counted when the gap closes, together with its corrupted frames).
        keep = max(end, last_start + 1)
        if keep > end:
            self._gap_bytes += keep - end
            self._gap_failed += int(np.count_nonzero((failed >= end) & (failed < keep)))
        frames = self._extract(buf, start, good)
        return frames, corrupted, skipped, start + keep

    def _fast_path(self, b: np.ndarray, buf: bytes, start: int) -> tuple[np.ndarray, int] | None:
        """The common case: the block starts at a frame and every whole frame in it is valid."""
        m = b.size // FRAME_SIZE
        if m == 0 or b[0] != 0x49:
            return None
        rows = b[: m * FRAME_SIZE].reshape(m, FRAME_SIZE)
        if not np.array_equal(rows[:, :17], np.broadcast_to(self._template, (m, 17))):
            return None
        frames = np.frombuffer(buf, self.dtype, m, start)
        summed = rows[:, :CHECKSUMMED].sum(axis=1, dtype=np.uint32)
        if not np.array_equal(summed, frames["checksum"]):
            return None
        return frames, m * FRAME_SIZE

    def _close_gap(self) -> tuple[int, int]:
        """A valid frame ends the open gap: (corrupted frames, bytes) it held."""
        gap = self._gap_bytes
        corrupted = max(self._gap_failed, gap // FRAME_SIZE)
        self._gap_bytes = 0
        self._gap_failed = 0
        return corrupted, gap

    @staticmethod
    def _non_overlapping(good: np.ndarray) -> np.ndarray:
        # Rare: a valid-looking frame inside another one (needs a matching checksum by chance).
        # Greedy from the left keeps the stream's own framing.
        kept: list[int] = []
        nxt = -1
        for p in good.tolist():
            if p >= nxt:
                kept.append(p)
                nxt = p + FRAME_SIZE
        return np.asarray(kept, dtype=good.dtype)

    def _extract(self, buf: bytes, start: int, good: np.ndarray) -> np.ndarray:
        if good.size == 0:
            return np.zeros(0, self.dtype)
        # Accepted frames come in contiguous runs; slice each run straight out of the buffer.
        breaks = np.flatnonzero(np.diff(good) != FRAME_SIZE) + 1
        if breaks.size > good.size // 8:
            # badly fragmented stream: one gather is cheaper than many small slices
            b = np.frombuffer(buf, np.uint8, len(buf) - start, start)
            rows = b[good[:, None] + np.arange(FRAME_SIZE)]
            return rows.reshape(-1).view(self.dtype)
        run_starts = np.concatenate(([0], breaks))
        run_ends = np.concatenate((breaks, [good.size]))
        runs = [
            np.frombuffer(buf, self.dtype, int(e - s), start + int(good[s]))
            for s, e in zip(run_starts.tolist(), run_ends.tolist(), strict=True)
        ]
        return runs[0] if len(runs) == 1 else np.concatenate(runs)


class StdbinDecoder:
    """Streaming decoder of Sixcal's raw-counts frames (nav bit 25 + extended bit 31).

    ``feed()`` takes whatever bytes arrived, keeps a partial frame for the next call, resyncs on
    ``IX`` + version + masks + size + checksum, and returns the decoded frames.
    """

    nav_mask = RAW_NAV_MASK
    ext_mask = RAW_EXT_MASK

    def __init__(self) -> None:
        self._scanner = _FrameScanner(RAW_FRAME_DTYPE, self.nav_mask, self.ext_mask)

    @property
    def stats(self) -> DecoderStats:
        return self._scanner.stats

    @property
    def pending_bytes(self) -> int:
        return self._scanner.pending_bytes

    def reset(self) -> int:
        """Drop the partial tail (new connection); returns frames counted as corrupted by doing so."""
        return self._scanner.reset()

    def feed(self, data: bytes | bytearray | memoryview) -> DecodedFrames:
        frames, corrupted, skipped = self._scanner.scan(data)
        if frames.size == 0:
            out = _empty()
        else:
            out = self._convert(frames)
        if out.invalid:
            # dropped frames leave a counter gap; as 'corrupted' the driver counts them as damaged, not lost
            self.stats.invalid += out.invalid
            self.stats.corrupted += out.invalid
            self.stats.frames -= out.invalid
        out.corrupted = corrupted + out.invalid
        out.skipped_bytes = skipped
        return out

    def _convert(self, frames: np.ndarray) -> DecodedFrames:
        return DecodedFrames(
            frames["counter"].astype(np.uint32),
            frames["validity"].astype(np.uint32),
            frames["counts"].astype(np.int32),
            frames["temperatures"].astype(np.float32),
        )


class StdbinFloatDecoder(StdbinDecoder):
    """Decoder for a unit sending the standard float blocks 5 (deg/s) and 6 (m/s²).

    Converts to counts with nominal scale factors (counts per rad/s for HJ*, counts per m/s² for HN*,
    e.g. from ``config/sensors.yaml``) so everything downstream sees the same int32 counts. The
    rounding to whole counts loses nothing that matters: one count is ~5e-6 rad/s and ~2.4e-6 m/s².
    """

    nav_mask = FLOAT_NAV_MASK
    ext_mask = FLOAT_EXT_MASK

    def __init__(self, nominal_factors: Mapping[str, float]) -> None:
        missing = [ch for ch in CHANNELS if ch not in nominal_factors]
        if missing:
            raise ValueError(f"nominal scale factors missing for {missing}")
        self._scanner = _FrameScanner(FLOAT_FRAME_DTYPE, self.nav_mask, self.ext_mask)
        f = np.array([nominal_factors[ch] for ch in CHANNELS], dtype=np.float64)
        f[:3] *= math.pi / 180.0  # deg/s -> rad/s folded into the factor
        self._factors = f

    def _convert(self, frames: np.ndarray) -> DecodedFrames:
        phys = np.concatenate([frames["rate_deg_s"], frames["accel_m_s2"]], axis=1).astype(np.float64)
        # NaN would cast to -2147483648 counts, a full-scale spike nobody could tell from a real one:
        # a frame with a non-finite rate or acceleration is dropped and counted instead
        ok = np.isfinite(phys).all(axis=1)
        invalid = int(ok.size - np.count_nonzero(ok))
        if invalid:
            frames, phys = frames[ok], phys[ok]
        counts = np.rint(phys * self._factors)
        np.clip(counts, -(2**31), 2**31 - 1, out=counts)
        return DecodedFrames(
            frames["counter"].astype(np.uint32),
            frames["validity"].astype(np.uint32),
            counts.astype(np.int32),
            frames["temperatures"].astype(np.float32),
            invalid=invalid,
        )


def sniff_layout(data: bytes) -> str | None:
    """``"raw"`` or ``"float"`` from the frames in ``data`` that pass their checksum, else None.

    For checking a real unit (e.g. bytes captured through ``spy://``) before trusting a decoder.
    """
    if len(StdbinDecoder().feed(data)):
        return "raw"
    if len(StdbinFloatDecoder(dict.fromkeys(CHANNELS, 1.0)).feed(data)):
        return "float"
    return None


# the layout and the encoder, importable from here as before
__all__ = [
    "CHECKSUM_SIZE",
    "EXT_RAW_COUNTS_BIT",
    "FLOAT_EXT_MASK",
    "FLOAT_FRAME_DTYPE",
    "FLOAT_NAV_MASK",
    "FRAME_SIZE",
    "NAV_ACCELERATION_BIT",
    "NAV_ROTATION_RATE_BIT",
    "NAV_TEMPERATURES_BIT",
    "RAW_EXT_MASK",
    "RAW_FRAME_DTYPE",
    "RAW_NAV_MASK",
    "SYNC",
    "TICKS_PER_SECOND",
    "VERSION",
    "DecodedFrames",
    "DecoderStats",
    "StdbinDecoder",
    "StdbinFloatDecoder",
    "encode_float_frames",
    "encode_frames",
    "sniff_layout",
]
