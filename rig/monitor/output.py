"""What the monitor writes: one JSON per station and day, and per station the span's trends."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from datetime import date
from pathlib import Path

import numpy as np

from rig.monitor.model import Flag, StationDay, StationSummary, Trend


def day_path(out: Path, d: StationDay) -> Path:
    return out / f"{d.network}.{d.station}" / f"{d.network}.{d.station}.{d.location}.{d.day}.json"


def write_days(out: Path, days: Sequence[StationDay]) -> list[Path]:
    paths = []
    for d in days:
        p = day_path(out, d)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(d.model_dump_json(indent=2) + "\n", encoding="utf-8")
        paths.append(p)
    return paths


def _line(x: np.ndarray, y: np.ndarray) -> float:
    return float(np.polyfit(x, y, 1)[0]) if x.size >= 2 and np.ptp(x) > 0 else 0.0


def summaries(days: Sequence[StationDay]) -> list[StationSummary]:
    """Per station: its flagged days and a line through each metric over the days not flagged for it
    (the apparent scale factors against the certificate, the DC offsets, the PSD excess)."""
    by_station: dict[tuple[str, str, str], list[StationDay]] = defaultdict(list)
    for d in days:
        by_station[(d.network, d.station, d.location)].append(d)
    out = []
    for (net, sta, loc), group in sorted(by_station.items()):
        group.sort(key=lambda d: d.day)
        t0 = date.fromisoformat(group[0].day)
        series: dict[tuple[str, str, str], list[tuple[float, float]]] = defaultdict(list)
        for d in group:
            x = float((date.fromisoformat(d.day) - t0).days)
            flagged = {(f.channel, f.metric) for f in d.flags}
            for c in d.channels:
                if c.reference is not None and (c.channel, "earth_rate") not in flagged \
                        and (c.channel, "gravity") not in flagged:
                    series[(c.channel, f"apparent {c.reference.quantity} deviation", "1")].append(
                        (x, c.reference.relative_deviation))
                if (c.channel, "hourly_step") not in flagged:
                    series[(c.channel, "DC offset", c.units)].append((x, c.dc_offset))
                if c.psd_excess_db is not None and (c.channel, "psd") not in flagged:
                    series[(c.channel, "PSD excess", "dB")].append((x, c.psd_excess_db))
        trends = []
        span = float((date.fromisoformat(group[-1].day) - t0).days)
        for (ch, metric, unit), pts in sorted(series.items()):
            xy = np.array(pts)
            slope = _line(xy[:, 0], xy[:, 1])
            trends.append(Trend(channel=ch, metric=metric, unit=unit, days=len(pts), slope_per_day=slope,
                                change_over_span=slope * span))
        out.append(StationSummary(network=net, station=sta, location=loc, first_day=group[0].day,
                                  last_day=group[-1].day, days=len(group),
                                  flagged_days=[d.day for d in group if d.flags], trends=trends))
    return out


def write_summaries(out: Path, items: Sequence[StationSummary]) -> list[Path]:
    paths = []
    for s in items:
        p = out / f"{s.network}.{s.station}" / f"{s.network}.{s.station}.{s.location}.summary.json"
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(s.model_dump_json(indent=2) + "\n", encoding="utf-8")
        paths.append(p)
    return paths


def grouped_reasons(flags: Sequence[Flag], channels: Sequence[str]) -> list[str]:
    """The flags' reasons with the channels that share one joined: "all channels: 1 gap(s), 3.00 h in all"."""
    by_text: dict[str, list[str]] = {}
    for f in flags:
        by_text.setdefault(f.reason.removeprefix(f"{f.channel} "), []).append(f.channel)
    out = []
    for text, chans in by_text.items():
        who = "all channels" if sorted(chans) == sorted(channels) and len(chans) > 1 else ",".join(chans)
        out.append(f"{who} {text}")
    return out
