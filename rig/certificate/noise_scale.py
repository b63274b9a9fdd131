"""The noise section in the certified scale factors: the noise analyses turn counts into rad/s and
m/s² with the inventory's scale factors (they run before, or without, a calibration); every figure,
curve and limit of the section is linear in 1/S, so each channel's part is multiplied by
S_inventory / S_certified once the certificate has its own S."""

from __future__ import annotations

from rig.certificate.model import NoiseFigure, NoiseSection


def _times(xs: list[float] | None, r: float) -> list[float] | None:
    return None if xs is None else [x * r for x in xs]


def _figure(f: NoiseFigure | None, r: float) -> NoiseFigure | None:
    if f is None:
        return None
    return f.model_copy(update={k: (None if getattr(f, k) is None else getattr(f, k) * r)
                                for k in ("value", "expanded_uncertainty", "lower", "upper")})


def in_certified_scale(noise: NoiseSection, ratio: dict[str, float]) -> NoiseSection:
    """``noise`` with each channel of ``ratio`` (S_inventory / S_certified) rescaled."""
    def r(ch: str) -> float:
        return ratio.get(ch, 1.0)

    values = [v.model_copy(update={
        "arw": _figure(v.arw, r(v.channel)), "bias_instability": _figure(v.bias_instability, r(v.channel)),
        "rrw": _figure(v.rrw, r(v.channel)),
        "read_off_arw": None if v.read_off_arw is None else v.read_off_arw * r(v.channel),
        "read_off_bias_instability": (None if v.read_off_bias_instability is None
                                      else v.read_off_bias_instability * r(v.channel))}) for v in noise.values]
    allan = [c.model_copy(update={"y": _times(c.y, r(c.channel)), "y2": _times(c.y2, r(c.channel)),
                                  "lo": _times(c.lo, r(c.channel)), "hi": _times(c.hi, r(c.channel))})
             for c in noise.allan]
    psd = [c.model_copy(update={"y": _times(c.y, r(c.channel))}) for c in noise.psd]
    temperature = [t.model_copy(update={"median": _times(t.median, r(t.channel)),
                                        "slope": None if t.slope is None else t.slope * r(t.channel)})
                   for t in noise.temperature]
    ord_ = [o.model_copy(update={"noise_rms": _times(o.noise_rms, r(o.channel)), "clip_rms": o.clip_rms * r(o.channel)})
            for o in noise.ord]
    scaled = {ch: x for ch, x in ratio.items() if any(v.channel == ch for v in noise.values) or
              any(c.channel == ch for c in noise.psd)}
    return noise.model_copy(update={"values": values, "allan": allan, "psd": psd, "temperature": temperature,
                                    "ord": ord_, "scaled_by": scaled})
