"""Conformity of the certified results with the sensor model's acceptance limits
(:mod:`rig.certificate.limits`): guarded acceptance of each scale factor and noise figure."""

from __future__ import annotations

from rig.certificate.limits import Limits, verdict
from rig.certificate.model import AxisResult, ConformityItem, NoiseSection
from rig.certificate.noise_figures import noise_conformity


def conformity(axes: list[AxisResult], noise: NoiseSection, limits: Limits) -> list[ConformityItem]:
    """One item per limited quantity with an uncertainty: value ± U against the limits, guard band w = k·U."""
    out = []
    for a in axes:
        lim = limits.scale_factor(a.channel)
        if lim is None:
            continue
        if a.primary.expanded_uncertainty is None:  # indicative: no verdict
            continue
        lo, hi = lim.nominal * (1 - lim.tolerance), lim.nominal * (1 + lim.tolerance)
        w = limits.guard_band_k * a.primary.expanded_uncertainty
        out.append(ConformityItem(channel=a.channel, quantity=f"scale factor ({a.primary.method})",
                                  value=a.primary.scale_factor, expanded_uncertainty=a.primary.expanded_uncertainty,
                                  unit=a.primary.unit, lower=lo, upper=hi, guard_band=w,
                                  verdict=verdict(a.primary.scale_factor, lo, hi, w)))
    for v in noise.values:
        out += noise_conformity(v, limits)
    return out
