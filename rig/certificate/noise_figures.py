"""A self-noise result's figures (ARW or VRW, bias instability, rate random walk) in the units the
certificate states them, and their guarded acceptance against the limits file's noise limits.

The certificate's noise and conformity tables, the run summary and the TUI's History take them from
here, so a figure and its verdict read the same in all of them.
"""

from __future__ import annotations

from typing import Any

from rig.certificate.limits import Limits, verdict
from rig.certificate.model import ConformityItem, NoiseFigure, NoiseValue
from rig.config import GYRO_CHANNELS
from rig.units import noise_factors


def noise_figure(nt: dict[str, Any], term: str, read_off_key: str, factor: float) -> NoiseFigure | None:
    """One fitted coefficient in its display unit (× ``factor``): an estimate with U = 2u and its 95 %
    interval, or an upper bound; for a result analysed before the fit, the read-off without U."""
    c = ((nt.get("fit") or {}).get("coefficients") or {}).get(term)
    if c is None:
        v = nt.get(read_off_key)
        return None if v is None else NoiseFigure(kind="read off", value=float(v) * factor)
    rng = tuple(c["tau_range"])
    if c["kind"] == "estimate":
        return NoiseFigure(kind="estimate", value=c["value"] * factor, expanded_uncertainty=2.0 * c["u"] * factor,
                           lower=c["lower"] * factor, upper=c["upper"] * factor, tau_range=rng)
    return NoiseFigure(kind="upper bound", value=c["upper"] * factor, upper=c["upper"] * factor, tau_range=rng)


def noise_value(channel: str, nt: dict[str, Any]) -> NoiseValue:
    gyro = channel in GYRO_CHANNELS

    def conv(v: float | None, f: float) -> float | None:
        return None if v is None else float(v) * f
    (f_n, f_b, f_k), units = noise_factors(gyro)
    return NoiseValue(channel=channel, arw=noise_figure(nt, "N", "arw", f_n), arw_unit=units[0],
                      bias_instability=noise_figure(nt, "B", "bias_instability", f_b), bias_unit=units[1],
                      rrw=noise_figure(nt, "K", "rrw", f_k), rrw_unit=units[2],
                      read_off_arw=conv(nt.get("arw"), f_n), read_off_bias_instability=conv(nt.get("bias_instability"), f_b),
                      bias_instability_tau=nt.get("bias_instability_tau"), n_samples=0, segments="")


QUANTITY_NAMES = {"bias_instability": "bias instability", "rrw": "rate random walk"}


def quantity_name(channel: str, quantity: str) -> str:
    """``angle random walk`` (a gyro's arw), ``velocity random walk`` (an accelerometer's), ..."""
    if quantity == "arw":
        return "angle random walk" if channel in GYRO_CHANNELS else "velocity random walk"
    return QUANTITY_NAMES[quantity]


def judged(v: NoiseValue, limits: Limits) -> list[tuple[str, ConformityItem]]:
    """Each figure of ``v`` that the limits file limits: its quantity (``arw``, ...) and verdict."""
    out: list[tuple[str, ConformityItem]] = []
    for lim in limits.noise_limits(v.channel):
        fig: NoiseFigure | None = getattr(v, lim.quantity)
        if fig is None:
            continue
        unit = {"arw": v.arw_unit, "bias_instability": v.bias_unit, "rrw": v.rrw_unit}[lim.quantity]
        out.append((lim.quantity, noise_item(v.channel, quantity_name(v.channel, lim.quantity), fig, unit,
                                             lim.max, limits)))
    return out


def noise_conformity(v: NoiseValue, limits: Limits) -> list[ConformityItem]:
    """The conformity items of the figures of ``v`` that the limits file limits."""
    return [item for _, item in judged(v, limits)]


def noise_item(channel: str, name: str, fig: NoiseFigure, unit: str, limit: float, limits: Limits) -> ConformityItem:
    """Guarded acceptance of a noise figure against its upper limit: an estimate as a scale factor is
    judged (w = guard_band_k × U); an upper bound passes when it is below the limit, and is marginal
    above it (the term may lie anywhere below the bound: conformity is neither shown nor excluded);
    a read-off without U (results analysed before the fit) with the limits' noise guard band."""
    if fig.kind == "estimate" and fig.expanded_uncertainty is not None:
        w = limits.guard_band_k * fig.expanded_uncertainty
        return ConformityItem(channel=channel, quantity=name, value=fig.value,
                              expanded_uncertainty=fig.expanded_uncertainty, unit=unit, lower=None, upper=limit,
                              guard_band=w, verdict=verdict(fig.value, None, limit, w))
    if fig.kind == "upper bound":
        return ConformityItem(channel=channel, quantity=f"{name} (95 % upper bound)", value=fig.value,
                              expanded_uncertainty=None, unit=unit, lower=None, upper=limit, guard_band=0.0,
                              verdict="pass" if fig.value <= limit else "marginal", bound=True)
    w = limits.noise_guard_band * limit
    return ConformityItem(channel=channel, quantity=f"{name} (read off, no U)", value=fig.value,
                          expanded_uncertainty=None, unit=unit, lower=None, upper=limit, guard_band=w,
                          verdict=verdict(fig.value, None, limit, w))
