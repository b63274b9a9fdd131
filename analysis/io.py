"""Reading recordings for analysis: any miniSEED of raw counts, or the data folder of a run.

Analysis never knows where data came from: a source is a miniSEED file, a folder searched
recursively for miniSEED (an SDS archive), or a run directory (its ``data/`` folder).
Segments (labelled time windows) are passed in as data; ``rig`` reads them from a run's journal.
"""

from __future__ import annotations

import re
import threading
from collections import OrderedDict
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import obspy
from pydantic import BaseModel, ConfigDict

from analysis.mseed_records import RecordError, check_whole


class AnalysisInputError(ValueError):
    """The input cannot be analysed (no such channel, dead channel, too short, ...)."""


class Segment(BaseModel):
    """A labelled time window, UNIX seconds (``start`` inclusive, ``end`` exclusive)."""

    label: str
    start: float
    end: float


class Piece(BaseModel):
    """One contiguous run of samples of one channel."""

    model_config = ConfigDict(arbitrary_types_allowed=True)

    channel: str
    start: float
    sampling_rate: float
    data: np.ndarray

    @property
    def end(self) -> float:
        """Time just after the last sample."""
        return self.start + len(self.data) / self.sampling_rate

    def times(self) -> np.ndarray:
        """Sample times, UNIX seconds."""
        return self.start + np.arange(len(self.data)) / self.sampling_rate


def _expand_sources(sources: Iterable[str | Path]) -> list[Path]:
    files: list[Path] = []
    for src in sources:
        p = Path(src)
        if p.is_dir():
            root = p / "data" if (p / "data").is_dir() else p
            files.extend(sorted(f for f in root.rglob("*") if f.is_file() and not f.name.startswith(".")))
        elif p.is_file():
            files.append(p)
        else:
            raise AnalysisInputError(f"{p}: no such file or directory")
    if not files:
        raise AnalysisInputError("no miniSEED files found in " + ", ".join(str(s) for s in sources))
    return files


_SDS_NAME = re.compile(r"^[^.]*\.[^.]*\.[^.]*\.([^.]+)\.[A-Z]\.\d{4}\.\d{3}$")


def _sds_channel(path: Path) -> str | None:
    """The channel an SDS file name (NET.STA.LOC.CHAN.TYPE.YEAR.DOY) carries, or None for other names."""
    m = _SDS_NAME.match(path.name)
    return m.group(1) if m else None


def read_stream(sources: Iterable[str | Path], channel: str | None = None,
                window: tuple[float, float] | None = None) -> obspy.Stream:
    """Read every miniSEED file of ``sources`` (optionally only ``channel``, and only the records that
    overlap ``window``, UNIX seconds) into one Stream.

    A file that is not a whole sequence of records (a torn write) is refused, naming the byte.
    """
    st = obspy.Stream()
    for f in _expand_sources(sources):
        if channel and _sds_channel(f) not in (None, channel):
            continue  # an SDS archive names the channel in each file: read only that channel's files
        try:
            # ObsPy skips what it cannot parse with only a warning: a torn file would lose data silently
            check_whole(f)
        except RecordError as exc:
            raise AnalysisInputError(str(exc)) from exc
        try:
            # a window lets libmseed skip the records outside it undecoded (a campaign's day file holds
            # 59 h of earth recording around a 15-minute tilt run)
            span = {} if window is None else {"starttime": obspy.UTCDateTime(window[0]),
                                              "endtime": obspy.UTCDateTime(window[1])}
            part = obspy.read(str(f), format="MSEED", channel=channel, **span) if channel else \
                obspy.read(str(f), **span)
        except Exception as exc:  # ObsPy raises several types for non-miniSEED input
            raise AnalysisInputError(f"{f}: not readable as miniSEED ({exc})") from exc
        st += part
    return st


#: the pieces of the channels read last, by their files' names, sizes and modification times: a run's
#: calibration steps and its certificate read the same channels in turn, and reading a simulated day's
#: channel costs as much as its PSD. Bounded so that a long record does not pin memory: 1.5 GiB holds
#: the six channels of 2.7 days at 100 Hz; older entries go first.
CACHE_BYTES = 3 << 29
_cache: OrderedDict[tuple, list[Piece]] = OrderedDict()
_cache_lock = threading.Lock()  # the TUI's engine thread and the TUI itself may both read


def clear_cache() -> None:
    """Forget every channel read (a worker process does, after each job: nothing to pin between runs)."""
    with _cache_lock:
        _cache.clear()


def _cache_key(sources: Sequence[str | Path], channel: str, window: tuple[float, float] | None) -> tuple | None:
    try:
        files = [f for f in _expand_sources(sources) if _sds_channel(f) in (None, channel)]
        return (channel, window,
                *((str(f.resolve()), st.st_size, st.st_mtime_ns) for f in files for st in [f.stat()]))
    except (AnalysisInputError, OSError):
        return None  # read_stream names the problem


def read_channel(sources: Sequence[str | Path], channel: str,
                 window: tuple[float, float] | None = None) -> list[Piece]:
    """All samples of ``channel`` as contiguous pieces in time order (gaps split pieces); with a
    ``window`` (UNIX seconds) those of the records overlapping it, and no error if there are none.

    Overlapping duplicates are merged away; data are float64 counts, read-only (they may be shared
    with the next caller that reads the same files unchanged).
    """
    key = _cache_key(sources, channel, window)
    with _cache_lock:
        if key is not None and key in _cache:
            _cache.move_to_end(key)
            return list(_cache[key])
    pieces = _read_channel(sources, channel, window)
    for p in pieces:
        p.data.flags.writeable = False
    size = sum(p.data.nbytes for p in pieces)
    if key is not None and size <= CACHE_BYTES:
        with _cache_lock:
            _cache[key] = pieces
            while sum(q.data.nbytes for v in _cache.values() for q in v) > CACHE_BYTES:
                _cache.popitem(last=False)
    return list(pieces)


def _read_channel(sources: Sequence[str | Path], channel: str,
                  window: tuple[float, float] | None = None) -> list[Piece]:
    st = read_stream(sources, channel, window)
    st = st.select(channel=channel)
    if len(st) == 0 and window is not None:
        return []  # the caller's segment selection says what is missing
    if len(st) == 0:
        raise AnalysisInputError(f"channel {channel} not found in {', '.join(map(str, sources))}")
    _one_sensor_one_rate(st, channel, sources)
    st.sort(keys=["starttime"])
    if _back_to_back(st):
        pieces = [_joined(st, channel)]
    else:
        st.merge(method=1)  # overlaps with identical data collapse; gaps become masked
        st = st.split()  # masked gaps -> separate traces
        st.sort(keys=["starttime"])
        pieces = [
            Piece(
                channel=channel,
                start=float(tr.stats.starttime.timestamp),
                sampling_rate=float(tr.stats.sampling_rate),
                data=np.asarray(tr.data, dtype=np.float64),
            )
            for tr in st
        ]
    # a float miniSEED can carry NaN or inf; one of them turns a whole PSD or fit into nulls
    bad = sum(int(np.count_nonzero(~np.isfinite(p.data))) for p in pieces)
    if bad:
        total = sum(p.data.size for p in pieces)
        raise AnalysisInputError(
            f"channel {channel} in {', '.join(map(str, sources))}: {bad} of {total} samples are NaN or infinite"
        )
    return pieces


def _one_sensor_one_rate(st: obspy.Stream, channel: str, sources: Sequence[str | Path]) -> None:
    """Refuse what no analysis can pool: one channel of two sensors (network.station.location), or
    one sensor's channel at two sampling rates (files from another program may hold either)."""
    where = ", ".join(map(str, sources))
    ids = sorted({tr.id for tr in st})
    if len(ids) > 1:
        raise AnalysisInputError(
            f"{where}: channel {channel} of {len(ids)} sensors ({', '.join(ids)}): give one sensor's files")
    rates = sorted({float(tr.stats.sampling_rate) for tr in st})
    if len(rates) > 1:
        first = {r: min(tr.stats.starttime for tr in st if tr.stats.sampling_rate == r) for r in rates}
        raise AnalysisInputError(
            f"{where}: channel {ids[0]} at {len(rates)} sampling rates ("
            + ", ".join(f"{r:g} Hz from {first[r].isoformat()}" for r in rates)
            + "): analyse each rate's part on its own")


def _back_to_back(st: obspy.Stream) -> bool:
    """True when each of the (time-sorted) traces, one sensor's at one rate (``_one_sensor_one_rate``),
    starts one sample after the last ended, as ObsPy's merge rounds it: the usual case of a run's
    archive (a trace per day file)."""
    rate = st[0].stats.sampling_rate
    return all(round((b.stats.starttime - a.stats.endtime) * rate) == 1
               for a, b in zip(st[:-1], st[1:], strict=True))


def _joined(st: obspy.Stream, channel: str) -> Piece:
    """Back-to-back traces as one float64 piece, filled in place: ObsPy's merge adds traces pairwise,
    copying the growing record each time (0.2 s per day file on a campaign's 59 h recordings)."""
    data = np.empty(sum(tr.stats.npts for tr in st), dtype=np.float64)
    i = 0
    for tr in st:
        data[i : i + tr.stats.npts] = tr.data
        i += tr.stats.npts
    first = st[0].stats
    return Piece(channel=channel, start=float(first.starttime.timestamp), sampling_rate=float(first.sampling_rate),
                 data=data)


def missing_samples(pieces: Sequence[Piece]) -> int:
    """Samples absent from the gaps between consecutive pieces of one channel (time order): what dropped
    or corrupted IMU frames leave in the data."""
    total = 0
    for a, b in zip(pieces, pieces[1:], strict=False):
        total += max(0, int(round((b.start - a.end) * a.sampling_rate)))
    return total


def require_live(piece_data: np.ndarray, channel: str) -> None:
    """Refuse a channel that carries no signal (all zeros or constant: 'nc', not connected)."""
    if piece_data.size == 0:
        raise AnalysisInputError(f"channel {channel}: no samples")
    if np.all(piece_data == piece_data[0]):
        raise AnalysisInputError(
            f"channel {channel} is constant ({piece_data[0]:g} counts in all {piece_data.size} samples): "
            "not connected ('nc') or dead; no scale factor can be computed"
        )
