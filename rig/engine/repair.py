"""Torn tails repaired before a resumed run appends: the archive cut to whole records, the journal to whole lines.

A kill or power loss can leave the last miniSEED record of a file cut short (or a tail of zeros),
channels that end at different times (a kill between two channels' writes), and a journal whose
last line is half written. Appending to any of them would glue new data to the fragment, so
``rig resume`` calls these first and journals what each one did. Where the recorder kept a tail
file (:mod:`rig.engine.sample_tail`), the frames a dead process had taken since its last chunk are
written into the archive first, as the records that chunk would have been.
"""

from __future__ import annotations

import json
import os
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from analysis.mseed_records import Records, scan_file
from rig.engine.archive_files import archive_files, last_end, sds_key
from rig.engine.recorder import Recorder
from rig.engine.sample_tail import TAIL_NAME, TailFile, read_tail


def _truncate(path: Path, size: int, *, remove_empty: bool = True) -> None:
    if size == 0 and remove_empty:  # an SDS file with no record left is no file (ObsPy cannot read it)
        path.unlink()
        return
    with open(path, "r+b") as fh:
        fh.truncate(size)
        fh.flush()
        os.fsync(fh.fileno())


def repair_archive(data_dir: Path, run_dir: Path | None = None) -> list[dict[str, Any]]:
    """Cut every file back to its last whole record, then every station's channels back to a common end.

    Returns one journal-ready dict per change (``what``: ``archive_tail`` or ``archive_trim``).
    """
    base = run_dir or data_dir
    repairs: list[dict[str, Any]] = []
    tables = _cut_torn(data_dir, base, repairs)
    recovered = recover_tail(data_dir, base)
    if recovered:
        repairs += recovered
        tables = _cut_torn(data_dir, base, repairs)  # read again: the tail's records are there now
    repairs += _trim_to_common_end(tables, base)
    return repairs


def _cut_torn(data_dir: Path, base: Path, repairs: list[dict[str, Any]]) -> dict[Path, Records]:
    """Every file cut back to its last whole record; the records of those that keep any."""
    tables: dict[Path, Records] = {}
    for f in archive_files(data_dir):
        recs = scan_file(f)
        keep = recs.good_prefix()
        if keep * recs.reclen < recs.size:
            _truncate(f, keep * recs.reclen)
            repairs.append({"what": "archive_tail", "file": str(f.relative_to(base)), "from_bytes": recs.size,
                            "to_bytes": keep * recs.reclen, "records_kept": keep,
                            "first_bad_byte": recs.first_bad_offset()})
        if keep:
            tables[f] = recs
    return tables


def recover_tail(data_dir: Path, base: Path | None = None) -> list[dict[str, Any]]:
    """Write the frames of the recorder's tail file into the archive, as the chunk its process did
    not live to write (or finish: records of that chunk already on disk are written again, whole).

    Returns the journal-ready dict (``what``: ``recorder_tail``), or nothing when there was no tail.
    """
    base = base or data_dir
    path = data_dir / TAIL_NAME
    tail = read_tail(path)
    rec = Recorder.from_tail(data_dir, tail) if tail is not None else None
    start = rec.pending_start() if rec is not None else None
    if tail is None or rec is None or start is None:
        TailFile(path, fsync=True).remove()
        return []
    # an interrupted chunk's records begin exactly where the written trace ended
    replaced = _cut_from(data_dir, (tail.state.network, tail.state.station, tail.state.location),
                         start - 0.5 / tail.state.sample_rate)
    samples = rec.write_now()
    TailFile(path, fsync=True).remove()
    return [{"what": "recorder_tail", "file": str(path.relative_to(base)), "samples_recovered": samples,
             "recovered_from": float(start), "recovered_until": float(rec.written_end or start), "records_replaced": replaced,
             "bytes": tail.torn_bytes}]


def _cut_from(data_dir: Path, station: tuple[str, str, str], t: float) -> int:
    """Cut every file of ``station`` back to its records that start before ``t``; returns records cut."""
    cut = 0
    for f in archive_files(data_dir):
        key = sds_key(f)
        if key is None or key[:3] != station:
            continue
        recs = scan_file(f)
        keep = good = recs.good_prefix()
        while keep and recs.start[keep - 1] >= t:
            keep -= 1
        if keep < good:
            _truncate(f, keep * recs.reclen)
            cut += good - keep
    return cut


def _trim_to_common_end(tables: dict[Path, Records], base: Path) -> list[dict[str, Any]]:
    """Drop each channel's trailing records that start after the shortest channel of its station ends.

    A kill between two channels' writes leaves one channel a chunk ahead; cut back like this, every
    channel ends within one record of the others, so a resumed run starts them all after one gap.
    """
    stations: dict[tuple[str, str, str], dict[str, list[Path]]] = defaultdict(lambda: defaultdict(list))
    for f in tables:
        key = sds_key(f)
        if key is not None:
            stations[key[:3]][key[3]].append(f)
    repairs: list[dict[str, Any]] = []
    for channels in stations.values():
        if len(channels) < 2:
            continue
        ends = {cha: max(last_end(tables[f]) for f in fs) for cha, fs in channels.items()}
        common = min(ends.values())
        for fs in channels.values():
            for f in fs:
                recs = tables[f]
                keep = recs.good_prefix()
                # a record starting at (or after) the common end holds nothing the others have
                tol = 1e-3 / float(np.nanmax(recs.rate[:keep]))
                while keep and recs.valid[keep - 1] and recs.start[keep - 1] > common - tol:
                    keep -= 1
                if keep < recs.good_prefix():
                    dropped = int(recs.npts[keep : recs.good_prefix()].sum())
                    _truncate(f, keep * recs.reclen)
                    repairs.append({"what": "archive_trim", "file": str(f.relative_to(base)),
                                    "from_bytes": recs.good_prefix() * recs.reclen, "to_bytes": keep * recs.reclen,
                                    "samples_dropped": dropped, "common_end": common})
    return repairs


def repair_journal(path: Path) -> dict[str, Any] | None:
    """End the journal on a whole line; a torn last line is moved to ``journal.torn-<n>.jsonl``.

    A last line that is whole JSON and only lacks its newline is kept and completed. Returns a
    journal-ready dict (``what``: ``journal_tail``) or None if the journal was whole.
    """
    if not path.exists():
        return None
    data = path.read_bytes()
    if not data or data.endswith(b"\n"):
        return None
    cut = data.rfind(b"\n") + 1
    fragment = data[cut:]
    try:
        whole = isinstance(json.loads(fragment), dict)
    except ValueError:
        whole = False
    if whole:
        with open(path, "ab") as fh:
            fh.write(b"\n")
            fh.flush()
            os.fsync(fh.fileno())
        return {"what": "journal_tail", "file": path.name, "at_byte": cut, "bytes": len(fragment),
                "action": "completed the last line (its newline was missing)"}
    n = 1
    while (side := path.with_name(f"{path.stem}.torn-{n}.jsonl")).exists():
        n += 1
    # the fragment is made durable in its side file before the journal lets go of it
    with open(side, "xb") as fh:
        fh.write(fragment)
        fh.flush()
        os.fsync(fh.fileno())
    _truncate(path, cut, remove_empty=False)  # a journal that was all fragment stays, empty
    return {"what": "journal_tail", "file": path.name, "at_byte": cut, "bytes": len(fragment),
            "side_file": side.name, "action": "moved the torn last line to the side file"}

