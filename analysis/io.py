"""Reading recordings for analysis: any miniSEED of raw counts, or the data folder of a run.

Analysis never knows where data came from: a source is a miniSEED file, a folder searched
recursively for miniSEED (an SDS archive), or a run directory (its ``data/`` folder).
Segments (labelled time windows) are passed in as data; ``rig`` reads them from a run's journal.
"""

from __future__ import annotations

import re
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


def read_stream(sources: Iterable[str | Path], channel: str | None = None) -> obspy.Stream:
    """Read every miniSEED file of ``sources`` (optionally only ``channel``) into one Stream.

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
            part = obspy.read(str(f), format="MSEED", channel=channel) if channel else obspy.read(str(f))
        except Exception as exc:  # ObsPy raises several types for non-miniSEED input
            raise AnalysisInputError(f"{f}: not readable as miniSEED ({exc})") from exc
        st += part
    return st


def read_channel(sources: Sequence[str | Path], channel: str) -> list[Piece]:
    """All samples of ``channel`` as contiguous pieces in time order (gaps split pieces).

    Overlapping duplicates are merged away; data are float64 counts.
    """
    st = read_stream(sources, channel)
    st = st.select(channel=channel)
    if len(st) == 0:
        raise AnalysisInputError(f"channel {channel} not found in {', '.join(map(str, sources))}")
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
