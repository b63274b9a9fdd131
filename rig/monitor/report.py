"""A report per station: the span's metrics over time (matplotlib) in a PDF through the certificate's
template engine (Typst), from the station-days and the summary the monitor wrote."""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Sequence
from datetime import date
from pathlib import Path

import numpy as np

from rig.monitor.model import StationDay, StationSummary
from rig.monitor.output import grouped_reasons

TEMPLATE = Path(__file__).resolve().parent / "templates" / "monitor.typ"
DEG_H = np.pi / 180.0 / 3600.0


def _figures(days: Sequence[StationDay], work: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = np.array([np.datetime64(date.fromisoformat(d.day)) for d in days])
    flagged = np.array([bool(d.flags) for d in days])
    channels = [c.channel for c in days[0].channels]

    def per_channel(get: object) -> dict[str, np.ndarray]:
        out = {}
        for ch in channels:
            vals = []
            for d in days:
                c = next((c for c in d.channels if c.channel == ch), None)
                v = get(c) if c is not None else None  # type: ignore[operator]
                vals.append(np.nan if v is None else v)
            out[ch] = np.array(vals, dtype=float)
        return out

    names = []

    def figure(name: str, title: str, ylabel: str, series: dict[str, np.ndarray],
               band: dict[str, np.ndarray] | None = None, limit: float | None = None) -> None:
        fig, ax = plt.subplots(figsize=(7.0, 2.4))
        for ch, y in series.items():
            line, = ax.plot(x, y, "o-", ms=3, lw=1, label=ch)
            if band is not None and ch in band:
                ax.fill_between(x, -band[ch], band[ch], color=line.get_color(), alpha=0.12, step="mid")
        if limit is not None:
            ax.axhline(limit, color="0.3", ls="--", lw=0.8)
        for xi in x[flagged]:
            ax.axvspan(xi - np.timedelta64(12, "h"), xi + np.timedelta64(12, "h"), color="red", alpha=0.06)
        ax.set_title(title, fontsize=9)
        ax.set_ylabel(ylabel, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=7, ncol=6, loc="best")
        ax.grid(alpha=0.3)
        fig.autofmt_xdate()
        fig.tight_layout()
        fig.savefig(work / f"{name}.svg")
        plt.close(fig)
        names.append(name)

    figure("availability", "Availability (lowest over the channels) and timing quality (lowest record)", "%",
           {"availability": np.array([100 * min(c.coverage.availability for c in d.channels) for d in days]),
            "timing": np.array([min((c.timing_quality_min for c in d.channels if c.timing_quality_min is not None),
                                    default=np.nan) for d in days])})
    refs = per_channel(lambda c: None if c.reference is None else 100 * c.reference.relative_deviation)
    tols = per_channel(lambda c: None if c.reference is None else 100 * c.reference.tolerance)
    refs = {k: v for k, v in refs.items() if np.isfinite(v).any()}
    figure("reference", "Apparent scale factor against the certificate (earth rate, gravity); shaded: U", "%",
           refs, {k: v for k, v in tols.items() if k in refs})
    figure("psd", "PSD median over the band, above the certificate's self-noise", "dB",
           per_channel(lambda c: c.psd_excess_db), limit=None)
    gyros = [c for c in channels if c.startswith("HJ")]
    steps = per_channel(lambda c: c.hourly_step / DEG_H if c.units == "rad/s" else c.hourly_step / 9.80665e-3)
    figure("steps_gyro", "Largest step between two hourly means, gyros", "deg/h", {k: steps[k] for k in gyros})
    figure("steps_acc", "Largest step between two hourly means, accelerometers", "mg",
           {k: v for k, v in steps.items() if k not in gyros})
    dc = per_channel(lambda c: c.dc_offset)
    dc0 = {k: (v - np.nanmedian(v)) / (DEG_H if k in gyros else 9.80665e-3) for k, v in dc.items()}
    figure("dc_gyro", "DC offset about its median, gyros", "deg/h", {k: dc0[k] for k in gyros})
    figure("dc_acc", "DC offset about its median, accelerometers", "mg", {k: v for k, v in dc0.items() if k not in gyros})
    return names


def render_report(summary: StationSummary, days: Sequence[StationDay], path: Path) -> Path:
    """The station's PDF report at ``path``."""
    import json

    import typst

    days = sorted(days, key=lambda d: d.day)
    with tempfile.TemporaryDirectory(prefix="sixcal-monitor-") as tmp:
        work = Path(tmp)
        shutil.copyfile(TEMPLATE, work / TEMPLATE.name)
        figures = _figures(days, work)
        flags = [{"day": d.day, "reasons": grouped_reasons(d.flags, [c.channel for c in d.channels])}
                 for d in days if d.flags]
        data = {"summary": summary.model_dump(mode="json"), "figures": figures, "flags": flags,
                "certificate": days[0].certificate, "inventory": Path(days[0].inventory).name}
        (work / "report.json").write_text(json.dumps(data), encoding="utf-8")
        pdf = typst.compile(str(work / TEMPLATE.name), root=str(work), sys_inputs={"data": "report.json"})
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(pdf)
    return path
