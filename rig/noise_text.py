"""A self-noise result as the run summary and the TUI's History show it: per channel its fitted
noise figures (ARW or VRW, bias instability, rate random walk) in the certificate's units, each with
its U or as a bound, and its verdict where the sensor model's limits file limits it.

The figures and verdicts come from :mod:`rig.certificate.noise_figures`, as the certificate's, and
the numbers are rounded by :func:`rig.result_text.value_text`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rig.certificate.limits import Limits, default_limits_path, load_limits
from rig.certificate.model import NoiseFigure
from rig.certificate.noise_figures import judged, noise_value
from rig.config import CHANNELS, GYRO_CHANNELS, load_sensors

#: the figures shown, in order: (NoiseValue field, short name of a gyro's, of an accelerometer's)
_FIGURES = (("arw", "ARW", "VRW"), ("bias_instability", "B", "B"), ("rrw", "RRW", "RRW"))


def run_limits(run_dir: Path) -> Limits | None:
    """The limits of the run's sensor model, or None when there are none (no verdict then)."""
    try:
        inv = run_dir / "sensors.yaml"
        model = load_sensors(inv).model if inv.is_file() else "IMU50"
        path = default_limits_path(model)
        return load_limits(path) if path.is_file() else None
    except Exception:  # noqa: BLE001 - a view of a run never fails for its limits file
        return None


def figure_text(fig: NoiseFigure, unit: str) -> str:
    """``0.00206 ± 0.00010 deg/√h``, ``< 0.14 deg/h`` (a 95 % bound) or ``0.00206 deg/√h (read off)``."""
    return f"{fig.result} {unit}" + (" (read off)" if fig.kind == "read off" else "")


def _per_channel(payload: dict[str, Any]) -> list[tuple[str, str, dict[str, Any]]]:
    """(recording label or "", channel, noise terms) of an Allan result, one recording or several."""
    groups = [("", payload.get("results"))]
    if isinstance(payload.get("recordings"), dict):
        groups = [(str(label), res) for label, res in payload["recordings"].items()]
    out = []
    for label, res in groups:
        if not isinstance(res, dict):
            continue
        for ch in CHANNELS:
            nt = (res.get(ch) or {}).get("noise") if isinstance(res.get(ch), dict) else None
            if isinstance(nt, dict):
                out.append((label, ch, nt))
    return out


def noise_texts(payload: dict[str, Any], limits: Limits | None) -> list[str]:
    """One line per channel (and recording) of an Allan result: ``HJX ARW 0.00210 ± 0.00011 deg/√h
    PASS, B < 0.039 deg/h PASS, RRW < 0.53 deg/h/√h``; none for a result without noise terms."""
    out = []
    for label, ch, nt in _per_channel(payload):
        try:
            v = noise_value(ch, nt)
        except (AttributeError, KeyError, TypeError, ValueError):  # a result the certificate could not read either
            continue
        verdicts = {q: item.verdict.upper() for q, item in judged(v, limits)} if limits is not None else {}
        parts = []
        for field, gyro_name, acc_name in _FIGURES:
            fig: NoiseFigure | None = getattr(v, field)
            if fig is None:
                continue
            unit = {"arw": v.arw_unit, "bias_instability": v.bias_unit, "rrw": v.rrw_unit}[field]
            name = gyro_name if ch in GYRO_CHANNELS else acc_name
            verdict = verdicts.get(field)
            parts.append(f"{name} {figure_text(fig, unit)}" + (f" {verdict}" if verdict else ""))
        if parts:
            out.append(f"{ch} " + ", ".join(parts) + (f" ({label})" if label else ""))
    return out


__all__ = ["figure_text", "noise_texts", "run_limits"]
