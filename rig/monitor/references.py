"""What a deployed sensor's certificate promises, per channel: from its StationXML and its JSON.

The StationXML gives the sensitivity S, the units and the orientation of each channel and the station's
coordinates; the certificate (the JSON beside it, same name) gives each scale factor's U, the
self-noise and the biases it measured, and names the limits file it was judged against.
"""

from __future__ import annotations

import math
from pathlib import Path

from pydantic import BaseModel, ValidationError

from rig.certificate.limits import Limits, load_limits
from rig.certificate.model import Certificate
from rig.config import REPO_ROOT

DEG = math.pi / 180.0


class MonitorInputError(ValueError):
    """An archive, StationXML, certificate or limits file the monitor cannot use (names the file)."""


class ChannelReference(BaseModel):
    channel: str
    units: str  # rad/s or m/s**2
    sensitivity: float  # counts per unit
    dip: float | None
    u_rel: float | None  # the certificate's U (k = 2) of S, relative
    self_noise_psd: float | None  # one-sided white-noise PSD, unit²/Hz
    bias: float = 0.0  # the certificate's bias, unit
    u_bias: float = 0.0  # its U, unit
    nominal: float | None = None  # the limits file's scale factor and relative tolerance
    tolerance: float | None = None
    noise_max_psd: float | None = None  # the limits file's white-noise maximum, as a PSD


class StationReference(BaseModel):
    network: str
    station: str
    location: str
    latitude_deg: float
    elevation_m: float
    certificate: str
    inventory: str
    channels: dict[str, ChannelReference]


def certificate_path(inventory: Path) -> Path:
    return inventory.with_suffix(".json")


def _white_psd(arw: float, gyro: bool) -> float:
    """2 N² from an ARW in deg/√h (gyro) or a VRW in m/s/√h (accelerometer)."""
    n = arw * DEG / 60.0 if gyro else arw / 60.0
    return 2.0 * n * n


def load_references(inventory: Path, certificate: Path | None = None) -> list[StationReference]:
    """One reference per station of the StationXML, with the certificate's U, noise and biases."""
    from obspy import read_inventory

    if not inventory.is_file():
        raise MonitorInputError(f"{inventory}: no such StationXML file")
    try:
        inv = read_inventory(str(inventory))
    except Exception as exc:
        raise MonitorInputError(f"{inventory}: not a StationXML file ({exc})") from None
    cert_path = certificate or certificate_path(inventory)
    if not cert_path.is_file():
        raise MonitorInputError(f"{cert_path}: no certificate beside the StationXML {inventory.name} "
                                "(give it with --certificate)")
    try:
        cert = Certificate.model_validate_json(cert_path.read_text(encoding="utf-8"))
    except (ValidationError, UnicodeDecodeError) as exc:
        raise MonitorInputError(f"{cert_path}: not a certificate ({str(exc).splitlines()[0]})") from None
    limits = _limits(cert, cert_path)
    u_rel = {a.channel: (a.primary.expanded_uncertainty / a.primary.scale_factor
                         if a.primary.expanded_uncertainty is not None else None) for a in cert.results}
    noise = {v.channel: v.arw.value for v in cert.noise.values if v.arw is not None}
    bias: dict[str, tuple[float, float]] = {}
    if cert.beyond is not None:
        bias |= {b.channel: (b.bias_deg_h * DEG / 3600.0, b.bias_expanded_deg_h * DEG / 3600.0)
                 for b in cert.beyond.biases}
        bias |= {b.channel: (b.bias_mg * 9.80665e-3, b.bias_expanded_mg * 9.80665e-3)
                 for b in cert.beyond.accelerometer_biases}
    out = []
    for net in inv:
        for sta in net:
            chans: dict[str, ChannelReference] = {}
            for cha in sta:
                sens = cha.response.instrument_sensitivity if cha.response is not None else None
                if sens is None or not sens.value:
                    raise MonitorInputError(f"{inventory}: {net.code}.{sta.code}.{cha.code} states no sensitivity")
                units = (sens.input_units or "").lower()
                gyro = units == "rad/s"
                sf = limits.scale_factor(cha.code) if limits else None
                nmax = next((n.max for n in (limits.noise_limits(cha.code) if limits else []) if n.quantity == "arw"),
                            None)
                b, ub = bias.get(cha.code, (0.0, 0.0))
                chans[cha.code] = ChannelReference(
                    channel=cha.code, units=units, sensitivity=float(sens.value), dip=cha.dip,
                    u_rel=u_rel.get(cha.code),
                    self_noise_psd=_white_psd(noise[cha.code], gyro) if cha.code in noise else None,
                    bias=b, u_bias=ub, nominal=sf.nominal if sf else None, tolerance=sf.tolerance if sf else None,
                    noise_max_psd=_white_psd(nmax, gyro) if nmax is not None else None)
            if not chans:
                continue
            loc = sta.channels[0].location_code
            out.append(StationReference(network=net.code, station=sta.code, location=loc,
                                        latitude_deg=sta.latitude, elevation_m=sta.elevation,
                                        certificate=cert.number, inventory=str(inventory), channels=chans))
    return out


def _limits(cert: Certificate, cert_path: Path) -> Limits | None:
    """The limits file the certificate names (relative to the repository when not absolute)."""
    path = Path(cert.limits_file)
    path = path if path.is_absolute() else REPO_ROOT / path
    if not path.is_file():
        return None
    try:
        return load_limits(path)
    except Exception as exc:
        raise MonitorInputError(f"{path} (named by {cert_path}): {exc}") from None
