"""iXblue STDBIN V3 frames of the IMU50: the layout, its numpy dtypes, and a vectorised encoder.

Frame layout (big-endian, 65 bytes):

======  ====  ===============================================================
offset  size  field
======  ====  ===============================================================
0       2     ``IX``
2       1     protocol version, 3
3       4     navigation bit mask
7       4     extended-navigation bit mask
11      4     external-sensor bit mask (0)
15      2     telegram size = 65 (whole frame, header and checksum included)
17      4     validity time, 100 µs ticks since power-up
21      4     frame counter
25      36    data blocks, navigation blocks in ascending bit order, then extended
61      4     checksum: plain sum of bytes 0..60, modulo 2**32
======  ====  ===============================================================

Two block layouts share this 65-byte container, so the masks (not the size) tell them apart:

* ``RAW``: navigation bit 25 (temperatures, 3 × float32) + extended bit 31 (Sixcal's raw-counts
  extension, 6 × int32 HJX HJY HJZ HNX HNY HNZ). This is what Sixcal records.
* ``FLOAT``: navigation bits 5 (rotation rate, 3 × float32 deg/s), 6 (acceleration, 3 × float32
  m/s²) and 25 (temperatures): the standard iXblue blocks, converted to counts with nominal factors.

The decoders are in :mod:`drivers.stdbin`; the encoder serves the simulator and the tests.
"""

from __future__ import annotations

import numpy as np

SYNC = b"IX"
VERSION = 3
FRAME_SIZE = 65
CHECKSUM_SIZE = 4
CHECKSUMMED = FRAME_SIZE - CHECKSUM_SIZE  # bytes covered by the checksum

NAV_ROTATION_RATE_BIT = 5
NAV_ACCELERATION_BIT = 6
NAV_TEMPERATURES_BIT = 25
EXT_RAW_COUNTS_BIT = 31

RAW_NAV_MASK = 1 << NAV_TEMPERATURES_BIT
RAW_EXT_MASK = 1 << EXT_RAW_COUNTS_BIT
FLOAT_NAV_MASK = (1 << NAV_ROTATION_RATE_BIT) | (1 << NAV_ACCELERATION_BIT) | (1 << NAV_TEMPERATURES_BIT)
FLOAT_EXT_MASK = 0

TICKS_PER_SECOND = 10_000  # validity time unit is 100 µs

_HEADER_FIELDS: list[tuple[str, str] | tuple[str, str, tuple[int, ...]]] = [
    ("sync", "S2"),
    ("version", "u1"),
    ("nav_mask", ">u4"),
    ("ext_mask", ">u4"),
    ("sensor_mask", ">u4"),
    ("size", ">u2"),
    ("validity", ">u4"),
    ("counter", ">u4"),
]

#: Sixcal's raw-counts frame: temperatures (nav bit 25) first, then the counts (extended bit 31).
RAW_FRAME_DTYPE = np.dtype(
    [*_HEADER_FIELDS, ("temperatures", ">f4", (3,)), ("counts", ">i4", (6,)), ("checksum", ">u4")]
)
#: The standard float blocks: rate (bit 5), acceleration (bit 6), temperatures (bit 25).
FLOAT_FRAME_DTYPE = np.dtype(
    [
        *_HEADER_FIELDS,
        ("rate_deg_s", ">f4", (3,)),
        ("accel_m_s2", ">f4", (3,)),
        ("temperatures", ">f4", (3,)),
        ("checksum", ">u4"),
    ]
)
assert RAW_FRAME_DTYPE.itemsize == FRAME_SIZE and FLOAT_FRAME_DTYPE.itemsize == FRAME_SIZE


def header_template(nav_mask: int, ext_mask: int) -> np.ndarray:
    """Bytes 0..16 every frame of one layout shares (sync, version, masks, size)."""
    head = np.zeros(1, np.dtype(_HEADER_FIELDS))
    head["sync"] = SYNC
    head["version"] = VERSION
    head["nav_mask"] = nav_mask
    head["ext_mask"] = ext_mask
    head["size"] = FRAME_SIZE
    return head.view(np.uint8)[:17].copy()


def _fill_header(
    frames: np.ndarray, nav_mask: int, ext_mask: int, counter: np.ndarray, validity: np.ndarray
) -> None:
    frames["sync"] = SYNC
    frames["version"] = VERSION
    frames["nav_mask"] = nav_mask
    frames["ext_mask"] = ext_mask
    frames["sensor_mask"] = 0
    frames["size"] = FRAME_SIZE
    frames["validity"] = validity
    frames["counter"] = counter


def _seal(frames: np.ndarray) -> bytes:
    """Write every frame's checksum (sum of its first 61 bytes) and return the bytes."""
    raw = frames.view(np.uint8).reshape(-1, FRAME_SIZE)
    frames["checksum"] = raw[:, :CHECKSUMMED].sum(axis=1, dtype=np.uint64) & 0xFFFFFFFF
    return frames.tobytes()


def encode_frames(
    counter: np.ndarray,
    validity_ticks: np.ndarray,
    counts: np.ndarray,
    temperatures: np.ndarray,
) -> bytes:
    """``n`` raw-counts frames as bytes (``n`` × 65), all fields big-endian.

    ``counter`` and ``validity_ticks`` wrap modulo 2**32 as the instrument's do.
    """
    counts = np.asarray(counts)
    n = counts.shape[0]
    if counts.shape != (n, 6) or np.shape(temperatures) != (n, 3):
        raise ValueError(
            f"counts must be (n, 6) and temperatures (n, 3), got {counts.shape}, {np.shape(temperatures)}"
        )
    frames = np.zeros(n, RAW_FRAME_DTYPE)
    _fill_header(
        frames,
        RAW_NAV_MASK,
        RAW_EXT_MASK,
        np.asarray(counter, dtype=np.int64) & 0xFFFFFFFF,
        np.asarray(validity_ticks, dtype=np.int64) & 0xFFFFFFFF,
    )
    frames["temperatures"] = temperatures
    frames["counts"] = counts
    return _seal(frames)


def encode_float_frames(
    counter: np.ndarray,
    validity_ticks: np.ndarray,
    rate_deg_s: np.ndarray,
    accel_m_s2: np.ndarray,
    temperatures: np.ndarray,
) -> bytes:
    """``n`` frames with the standard float blocks 5, 6 and 25 (for tests and alternative units)."""
    n = np.shape(rate_deg_s)[0]
    frames = np.zeros(n, FLOAT_FRAME_DTYPE)
    _fill_header(
        frames,
        FLOAT_NAV_MASK,
        FLOAT_EXT_MASK,
        np.asarray(counter, dtype=np.int64) & 0xFFFFFFFF,
        np.asarray(validity_ticks, dtype=np.int64) & 0xFFFFFFFF,
    )
    frames["rate_deg_s"] = rate_deg_s
    frames["accel_m_s2"] = accel_m_s2
    frames["temperatures"] = temperatures
    return _seal(frames)
