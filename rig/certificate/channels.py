"""The certificate's channels as its StationXML states them: every connected channel of the unit.

A channel a method of the runs calibrated carries its certified scale factor; any other connected
channel (HNY, which no reference method calibrates) the inventory's value, flagged as not calibrated,
so that the recordings of all six channels can be used. The response is the one the inventory states
for the model (``response:`` in ``sensors.yaml``) at the IMU sample rate of the runs' rig files, the
orientation the mounting the runs recorded (:mod:`rig.certificate.orientation`).
"""

from __future__ import annotations

from collections.abc import Sequence

from analysis.io import AnalysisInputError
from rig.calibration_context import CalibrationContext
from rig.certificate.model import AxisResult, ChannelMetadata, MethodResult
from rig.certificate.orientation import certificate_orientation
from rig.config import GYRO_CHANNELS, ModelResponse, SensorInventory, SensorSpec
from rig.engine.events import JournalEvent
from rig.kinds.imu import ImuConfig
from rig.run_dir import RunDir


def imu_sample_rate(runs: Sequence[RunDir]) -> float:
    """The IMU sample rate (Hz) the runs' own rig files set; one for all of them."""
    rates: dict[float, list[str]] = {}
    for run in runs:
        rig = run.rig()
        for name in rig.names_of_kind("imu"):
            cfg = rig.instruments[name]
            assert isinstance(cfg, ImuConfig)
            rates.setdefault(cfg.output_rate, []).append(str(run.rig_file))
    if len(rates) != 1:
        found = "; ".join(f"{rate:g} Hz in {', '.join(files)}" for rate, files in rates.items()) or "no IMU"
        raise AnalysisInputError(f"the runs' rig files do not agree on one IMU sample rate ({found}): a "
                                 "StationXML channel has one")
    return next(iter(rates))


def channel_metadata(runs: Sequence[tuple[str, Sequence[JournalEvent]]], *, connected: Sequence[str],
                     axes: Sequence[AxisResult], inventory: SensorInventory, spec: SensorSpec,
                     ctx: CalibrationContext, sample_rate: float) -> list[ChannelMetadata]:
    """One entry per connected channel, in channel order; ``runs`` are ``(run_id, journal events)``."""
    tolerances = (f"pier mark ±{ctx.heading_tol_deg:g}°, placement ±{ctx.placement_tol_deg:g}°, levelled within "
                  f"±{ctx.level_tol_deg:g}°")
    orientation = certificate_orientation(runs, tolerances)
    response = inventory.response
    certified = {a.channel: a.primary for a in axes}
    out = []
    for ch in connected:
        gyro = ch in GYRO_CHANNELS
        units = "rad/s" if gyro else "m/s**2"
        m = certified.get(ch)
        if m is not None:
            sensitivity, note = m.scale_factor, _certified_note(m)
        else:
            sensitivity, note = inventory.scale_factor(spec, ch), _inventory_note(spec, ch)
        d = None if orientation.directions is None else orientation.directions[ch[-1]]
        lp = response.lowpass
        out.append(ChannelMetadata(
            channel=ch, quantity="rotation rate" if gyro else "acceleration", input_units=units,
            sensitivity=sensitivity, sensitivity_frequency=response.sensitivity_frequency, calibrated=m is not None,
            sensitivity_note=note, sample_rate=sample_rate, lowpass_corner=None if lp is None else lp.corner,
            lowpass_order=None if lp is None else lp.order, response_note=_response_note(response, sample_rate),
            azimuth=None if d is None else d.azimuth, dip=None if d is None else d.dip,
            orientation_note=orientation.note))
    return out


def _certified_note(m: MethodResult) -> str:
    if m.expanded_uncertainty is None:
        return f"calibrated by {m.method}: {m.result}, indicative (no uncertainty stated)"
    k = "" if m.k is None else f", k = {m.k:.3g}"
    return f"calibrated by {m.method}: {m.result} {m.unit} (U{k})"


def _inventory_note(spec: SensorSpec, channel: str) -> str:
    entry = spec.channels.get(channel)
    if entry is None or entry.scale_factor is None:
        what = "the model's nominal value"
    else:
        what = "the unit's value" + (f" ({entry.source})" if entry.source else "")
    return (f"NOT CALIBRATED by this certificate (no method of these runs calibrates {channel}): {what} from the "
            "sensor inventory")


def _response_note(response: ModelResponse, sample_rate: float) -> str:
    nyquist = sample_rate / 2.0
    if response.lowpass is None:
        shape = (f"flat from DC to Nyquist ({nyquist:g} Hz): a sensor stage of the sensitivity without poles or "
                 "zeros")
    else:
        shape = (f"a sensor stage of the sensitivity with a {response.lowpass.order}-pole Butterworth low-pass at "
                 f"{response.lowpass.corner:g} Hz")
    source = f"; {response.source}" if response.source else ""
    return f"{shape}, then the digitiser at {sample_rate:g} Hz (the rig file's imu sample_rate){source}"
