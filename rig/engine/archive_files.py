"""A run's SDS archive as files and record spans: which files, where each channel ends, where data begin again.

Read from the records' fixed headers (:mod:`analysis.mseed_records`), without decoding: the repair
before a resume, the resume point (where the data stop) and the run summary (the gap a resume left)
ask here.
"""

from __future__ import annotations

import math
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from analysis.mseed_records import Records, scan_file


def archive_files(data_dir: Path) -> list[Path]:
    """The archive's files (not the recorder's tail file, nor anything else whose name starts with '.')."""
    if not data_dir.is_dir():
        return []
    return sorted(f for f in data_dir.rglob("*") if f.is_file() and not f.name.startswith("."))


def sds_key(path: Path) -> tuple[str, str, str, str] | None:
    """(NET, STA, LOC, CHAN) of an SDS file name NET.STA.LOC.CHAN.D.YEAR.DOY; None for other names."""
    parts = path.name.split(".")
    if len(parts) != 7 or parts[4] != "D":
        return None
    return parts[0], parts[1], parts[2], parts[3]


def _day(path: Path) -> tuple[int, int]:
    year, doy = path.name.split(".")[-2:]
    return (int(year), int(doy)) if year.isdigit() and doy.isdigit() else (0, 0)


def last_end(recs: Records) -> float:
    """Time just after the last sample of a file's whole records (-inf without any)."""
    ends = recs.end[: recs.good_prefix()]
    return float(np.nanmax(ends)) if ends.size else float("-inf")


def _by_channel(data_dir: Path) -> dict[str, list[Path]]:
    out: dict[str, list[Path]] = {}
    for f in archive_files(data_dir):
        key = sds_key(f)
        if key is not None:
            out.setdefault(key[3], []).append(f)
    for files in out.values():
        files.sort(key=_day)
    return out


def archive_ends(data_dir: Path) -> dict[str, float]:
    """Where each channel of the archive ends, from its newest day file."""
    ends = {cha: last_end(scan_file(files[-1])) for cha, files in _by_channel(data_dir).items()}
    return {cha: end for cha, end in ends.items() if math.isfinite(end)}


def data_after(data_dir: Path, channel: str, t: float) -> float | None:
    """When ``channel``'s data begin again after ``t`` (the first record starting later), or None.

    Only the day files from the one holding ``t`` on are read."""
    d = datetime.fromtimestamp(t, tz=UTC)
    first_day = (d.year, d.timetuple().tm_yday)
    for f in _by_channel(data_dir).get(channel, []):
        if _day(f) < first_day:
            continue
        recs = scan_file(f)
        starts = recs.start[: recs.good_prefix()]
        if not starts.size:
            continue
        later = starts[starts > t + 0.5 / float(np.nanmax(recs.rate[: recs.good_prefix()]))]
        if later.size:
            return float(later.min())
    return None
