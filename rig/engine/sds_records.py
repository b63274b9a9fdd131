"""miniSEED records of the recorder's SDS archive: the file of a channel-day, STEIM2 records with timing
quality and clock flag, and an unbuffered write that either writes everything or raises."""

from __future__ import annotations

import errno
import io
from datetime import UTC, datetime
from importlib.metadata import entry_points
from pathlib import Path

import numpy as np
import obspy

RECORD_LENGTH = 512
#: ObsPy's miniSEED writer, looked up once as ObsPy's plugin entry point: ``Trace.write`` looks it up
#: through the package metadata on every call, which was most of what a chunk cost in ObsPy
_WRITE_MSEED = next(iter(entry_points(group="obspy.plugin.waveform.MSEED", name="writeFormat"))).load()
CLOCK_FLAGS_BYTE = 37  # I/O and clock flags in the fixed header (SEED 2.4, field 12)
CLOCK_LOCKED = 0x20  # its bit 5


def sds_path(root: Path, net: str, sta: str, loc: str, cha: str, t: float) -> Path:
    """The SDS file for a channel and the day of ``t``: YEAR/NET/STA/CHAN.D/NET.STA.LOC.CHAN.D.YEAR.DOY."""
    d = datetime.fromtimestamp(t, tz=UTC)
    doy = d.timetuple().tm_yday
    return root / f"{d.year}" / net / sta / f"{cha}.D" / f"{net}.{sta}.{loc}.{cha}.D.{d.year}.{doy:03d}"


def write_fully(fh: io.RawIOBase, data: bytes) -> None:
    """Write all of ``data`` to an unbuffered file: a short write is continued, so a disk that fills
    shows as the error the next write gets (no space, file too large), not as a short count."""
    view = memoryview(data)
    while view:
        n = fh.write(view)
        if not n:
            raise OSError(errno.EIO, "the file system accepted no bytes")
        view = view[n:]


def steim2_records(
    header: dict[str, str | float], t0: float, samples: np.ndarray, quality: int, locked: bool
) -> tuple[list[bytes], np.ndarray]:
    """One channel's samples as STEIM2 records in memory, with timing quality and clock flag, and the
    number of samples in each record. ``header``: the trace's network, station, location, channel
    and sampling_rate."""
    tr = obspy.Trace(
        data=np.ascontiguousarray(samples, dtype=np.int32),
        header={
            **header, "starttime": obspy.UTCDateTime(t0),
            "mseed": {"blkt1001": {"timing_quality": quality}},  # ObsPy writes blockette 1001 from this
        },
    )
    buf = io.BytesIO()
    _WRITE_MSEED(obspy.Stream([tr]), buf, encoding="STEIM2", reclen=RECORD_LENGTH)
    recs = np.frombuffer(buf.getvalue(), dtype=np.uint8).reshape(-1, RECORD_LENGTH).copy()
    if locked:  # ObsPy's writer has no clock flags: set the fixed-header bit in each record
        recs[:, CLOCK_FLAGS_BYTE] |= CLOCK_LOCKED
    # our own records: big-endian, fixed length; samples per record at bytes 30-31 (SEED field 7)
    npts = recs[:, 30].astype(np.int64) * 256 + recs[:, 31]
    return [r.tobytes() for r in recs], npts
