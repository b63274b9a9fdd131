"""The certificate's figures, drawn by matplotlib from the certificate model only (SVG, vector).

Each figure has a gyro panel and an accelerometer panel, one colour per axis (X, Y, Z the same colour
in every figure), so a reader compares axes at a glance. The SVG output is made byte-stable (fixed hash
salt, no date) so the same certificate content gives the same files.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402

from analysis.psd import PAPER_LOWPASS_HZ  # noqa: E402
from rig.certificate.model import Certificate, Curve, TemperatureCurve  # noqa: E402
from rig.units import RAD_S_TO_DEG_H  # noqa: E402

COLOURS = {"X": "#1f77b4", "Y": "#d62728", "Z": "#2ca02c"}
plt.rcParams.update({"svg.hashsalt": "sixcal", "font.size": 8, "axes.titlesize": 9, "axes.grid": True,
                     "grid.alpha": 0.3, "legend.fontsize": 7, "figure.dpi": 100})


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, format="svg", metadata={"Date": None})
    plt.close(fig)
    return path


def _panels(title_g: str, title_a: str, height: float = 2.6) -> tuple[plt.Figure, Axes, Axes]:
    fig, (ag, aa) = plt.subplots(1, 2, figsize=(7.0, height))
    ag.set_title(title_g)
    aa.set_title(title_a)
    return fig, ag, aa


def _empty(ax: Axes, text: str) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, color="0.4")
    ax.set_xticks([])
    ax.set_yticks([])


def results_figure(cert: Certificate, path: Path) -> Path:
    """Each scale factor with its U (k = 2) relative to the limits' nominal, and the tolerance band."""
    rows = []
    for a in cert.results:
        for m in (a.primary, a.secondary):
            if m is not None:
                rows.append((a.channel, m))
    lim = {c.channel: c for c in cert.conformity if c.quantity.startswith("scale factor")}
    fig, ax = plt.subplots(figsize=(7.0, 0.6 + 0.45 * max(len(rows), 1)))
    for i, (ch, m) in enumerate(rows):
        ref = lim[ch] if ch in lim else None
        nominal = 0.5 * (ref.lower + ref.upper) if ref and ref.lower and ref.upper else m.scale_factor
        rel = (m.scale_factor / nominal - 1) * 100
        if m.expanded_uncertainty is None:  # indicative: the value alone, hollow
            ax.plot([rel], [i], "o", mfc="none", color=COLOURS[ch[-1]])
        else:
            err = m.expanded_uncertainty / nominal * 100
            ax.errorbar([rel], [i], xerr=[err], fmt="o", color=COLOURS[ch[-1]], capsize=3)
        if ref and ref.lower and ref.upper:
            tol = (ref.upper / nominal - 1) * 100
            ax.fill_betweenx([i - 0.4, i + 0.4], -tol, tol, color="0.9", zorder=0)
    ax.axvline(0, color="0.5", lw=0.8)
    ax.set_yticks(range(len(rows)), [f"{ch} {m.method}\n{m.result}" for ch, m in rows], fontsize=7)
    ax.set_ylim(-0.6, len(rows) - 0.4)
    ax.invert_yaxis()
    ax.set_xlabel("deviation from the nominal scale factor, % (grey: tolerance; bars: U, k = 2)")
    return _save(fig, path)


def _by_kind(curves: list[Curve]) -> tuple[list[Curve], list[Curve]]:
    return [c for c in curves if c.channel[1] == "J"], [c for c in curves if c.channel[1] == "N"]


def allan_figure(cert: Certificate, path: Path) -> Path:
    """ADEV (solid, with its 68 % confidence band) and MDEV (dashed) of every channel."""
    fig, ag, aa = _panels("gyros: Allan deviation (deg/h)", "accelerometers: Allan deviation (m/s²)", 3.0)
    gyros, accs = _by_kind(cert.noise.allan)
    for ax, curves, f in ((ag, gyros, RAD_S_TO_DEG_H), (aa, accs, 1.0)):
        if not curves:
            _empty(ax, "not measured")
            continue
        for c in curves:
            col = COLOURS[c.channel[-1]]
            x = np.asarray(c.x)
            ax.loglog(x, np.asarray(c.y) * f, color=col, label=f"{c.channel} ADEV")
            if c.lo and c.hi:
                ax.fill_between(x, np.asarray(c.lo) * f, np.asarray(c.hi) * f, color=col, alpha=0.15, lw=0)
            if c.y2:
                ax.loglog(x, np.asarray(c.y2) * f, color=col, ls="--", lw=0.9, label=f"{c.channel} MDEV")
        ax.set_xlabel("τ (s)")
        ax.legend(ncol=2)
    return _save(fig, path)


def psd_figure(cert: Certificate, path: Path) -> Path:
    fig, ag, aa = _panels("gyros: √PSD (rad/s/√Hz)", "accelerometers: √PSD (m/s²/√Hz)")
    gyros, accs = _by_kind(cert.noise.psd)
    for ax, curves in ((ag, gyros), (aa, accs)):
        if not curves:
            _empty(ax, "not measured")
            continue
        for c in curves:
            # near and above the low-pass corner the spectrum shows the filter, not the sensor: leave it out
            x, y = np.asarray(c.x), np.asarray(c.y)
            keep = x <= 0.9 * PAPER_LOWPASS_HZ
            ax.loglog(x[keep], y[keep], color=COLOURS[c.channel[-1]], lw=0.8, label=c.channel)
        ax.set_xlabel("frequency (Hz)")
        ax.legend()
    return _save(fig, path)


def temperature_figure(cert: Certificate, path: Path) -> Path:
    """√PSD at 1 Hz (the fit band nearest 1 Hz) against the temperature, with the linear fit."""
    fig, ag, aa = _panels("gyros: noise at 1 Hz vs temperature", "accelerometers: noise at 1 Hz vs temperature")
    curves = cert.noise.temperature
    chosen: dict[str, TemperatureCurve] = {}
    for c in curves:
        best = chosen.get(c.channel)
        if best is None or abs(math.log(c.band_centre)) < abs(math.log(best.band_centre)):
            chosen[c.channel] = c
    for ax, kind in ((ag, "J"), (aa, "N")):
        sel = [c for c in chosen.values() if c.channel[1] == kind]
        if not sel:
            _empty(ax, "not measured (needs recordings at two or more temperatures)")
            continue
        for c in sel:
            t, y = np.asarray(c.temperatures), np.asarray(c.median) * 1e6  # micro-units: no offset label
            col = COLOURS[c.channel[-1]]
            ax.plot(t, y, "o", color=col, label=f"{c.channel} ({c.band_centre:.3g} Hz)")
            if len(t) >= 2:
                b, a = np.polyfit(t, y, 1)
                tt = np.linspace(t.min(), t.max(), 2)
                ax.plot(tt, a + b * tt, color=col, lw=0.8)
        ax.set_xlabel("temperature (°C, multimeter)")
        ax.set_ylabel(f"√PSD (µ{sel[0].unit}/√Hz)")
        ax.legend()
    return _save(fig, path)


def ord_figure(cert: Certificate, path: Path) -> Path:
    """Operating range: band-RMS self-noise per half-octave and the clip level of a full-scale sine."""
    fig, ag, aa = _panels("gyros: operating range (rad/s RMS)", "accelerometers: operating range (m/s² RMS)")
    gyros = [o for o in cert.noise.ord if o.channel[1] == "J"]
    accs = [o for o in cert.noise.ord if o.channel[1] == "N"]
    for ax, curves in ((ag, gyros), (aa, accs)):
        if not curves:
            _empty(ax, "not measured")
            continue
        for o in curves:
            ax.loglog(o.band_centres, o.noise_rms, color=COLOURS[o.channel[-1]], label=f"{o.channel} noise")
        ax.axhline(curves[0].clip_rms, color="k", ls=":", label="clip (full-scale sine)")
        ax.set_xlabel("frequency (Hz), half-octave bands")
        ax.legend(fontsize=6)
    return _save(fig, path)


FIGURES: dict[str, Callable[[Certificate, Path], Path]] = {
    "results.svg": results_figure,
    "allan.svg": allan_figure,
    "psd.svg": psd_figure,
    "temperature.svg": temperature_figure,
    "ord.svg": ord_figure,
}


def draw_all(cert: Certificate, out_dir: Path) -> list[Path]:
    """Every figure of the certificate into ``out_dir``."""
    return [fn(cert, out_dir / name) for name, fn in FIGURES.items()]
