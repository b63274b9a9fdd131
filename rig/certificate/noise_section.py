"""The certificate's noise section: each channel's noise figures with U, the Allan and PSD curves, the
noise against temperature and the operating range, from the runs' noise analyses."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rig.certificate.collected import Collected
from rig.certificate.model import Curve, NoiseSection, NoiseValue, OrdCurve, TemperatureCurve
from rig.certificate.noise_figures import noise_value
from rig.certificate.runs import CertificateInputError
from rig.config import CHANNELS


def _log_decimate(x: list[float], y: list[float], n: int = 400) -> tuple[list[float], list[float]]:
    xa, ya = np.asarray(x), np.asarray(y)
    keep = xa > 0
    xa, ya = xa[keep], ya[keep]
    if xa.size <= n:
        return [float(v) for v in xa], [float(v) for v in ya]
    idx = np.unique(np.geomspace(1, xa.size, n).astype(int) - 1)
    return [float(v) for v in xa[idx]], [float(v) for v in ya[idx]]


def _short_tau(sections: list[dict[str, Any]]) -> dict[str, Any]:
    """The dominant noise type at the shortest τ (the first Allan section), named as Table 1 of the paper
    does: a slope of −1/2 is white noise of the rate (angle random walk) or acceleration (velocity r. w.)."""
    if not sections:
        return {}
    s = sections[0]
    name = str(s["noise_type"])
    if s.get("rounded_slope") == -0.5:
        name = f"white noise ({name})"
    return {"short_tau_noise": name, "short_tau_range": (float(s["tau_min"]), float(s["tau_max"]))}


def _allan(src: str, res: dict[str, Any], out: NoiseSection) -> None:
    for ch in CHANNELS:
        if ch not in res:
            continue
        a, nt = res[ch]["allan"], res[ch]["noise"]
        v = noise_value(ch, nt).model_copy(update={"n_samples": int(a["n_samples"]), "segments": src,
                                                 **_short_tau(nt.get("sections") or [])})
        out.values.append(v)
        out.allan.append(Curve(channel=ch, x=a["taus"], y=a["adev"], y2=a["mdev"], lo=a["adev_lo"],
                               hi=a["adev_hi"], unit=a["unit"]))


def _psd(src: str, res: dict[str, Any], out: NoiseSection) -> None:
    for ch in CHANNELS:
        if ch in res:
            p = res[ch]["psd"]
            f, s = _log_decimate(p["frequency"], p["psd"])
            out.psd.append(Curve(channel=ch, x=f, y=[math.sqrt(max(v, 0.0)) for v in s], unit=p["unit"]))


def _temperature(src: str, res: dict[str, Any], out: NoiseSection) -> None:
    for ch in CHANNELS:
        if ch not in res:
            continue
        t = res[ch]
        for fit in t["fits"]:
            j = int(np.argmin(np.abs(np.asarray(t["band_centres"]) - fit["band_centre"])))
            out.temperature.append(TemperatureCurve(
                channel=ch, temperatures=t["temperatures"], band_centre=fit["band_centre"],
                median=[row[j] for row in t["median"]], slope=fit["slope"], unit=t["unit"]))


def _ord(src: str, res: dict[str, Any], out: NoiseSection) -> None:
    for ch in CHANNELS:
        if ch in res:
            o = res[ch]
            out.ord.append(OrdCurve(channel=ch, band_centres=o["band_centres"], noise_rms=o["noise_rms"],
                                    clip_rms=o["clip_rms"], unit=o["unit"], convention=o["convention"]))


#: the certificate's noise section, part by part, in the order it shows them
_NOISE_PARTS = {"allan": _allan, "psd": _psd, "temperature": _temperature, "ord": _ord}


def noise_section(c: Collected) -> NoiseSection:
    """The noise section of the collected noise analyses (the latest of each kind)."""
    out = NoiseSection()
    for kind, part in _NOISE_PARTS.items():
        if kind in c.noise:
            src, res = c.noise[kind]
            try:
                part(src, res, out)
            except (ValueError, IndexError) as exc:  # arrays of the model's types that do not fit together
                raise CertificateInputError(f"{src}: the {kind} result cannot be used: "
                                            f"{str(exc).splitlines()[0]}") from None
    out.values = [_longest_b(v, c.allans) for v in out.values]
    return out


def _longest_b(v: NoiseValue, allans: list[tuple[str, str, dict[str, Any]]]) -> NoiseValue:
    """The bias instability from the longest quiet recording of the channel (the earth streams: a
    self-noise hour ends at τ where the Allan deviation still falls as τ^-1/2)."""
    best = max(((src, res[v.channel]) for _, src, res in allans if v.channel in res),
               key=lambda p: int(p[1]["allan"]["n_samples"]), default=None)
    if best is None or int(best[1]["allan"]["n_samples"]) <= v.n_samples:
        return v
    src, res = best
    b = noise_value(v.channel, res["noise"])
    return v.model_copy(update={"bias_instability": b.bias_instability, "bias_instability_source": src,
                                "bias_instability_samples": int(res["allan"]["n_samples"])})
