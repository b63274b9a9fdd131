"""The certificate's channels as StationXML (ObsPy ``Inventory``), and the PPSD arguments that go with it.

Every connected channel of the unit (:mod:`rig.certificate.channels`), in rad/s (HJ*, rotation rate)
or m/s**2 (HN*), with the certified sensitivity in counts per unit at the stated frequency (the
inventory's value, flagged as not calibrated, for a channel no method calibrated), the orientation of
the recorded mounting, and the response the inventory states for the model: a sensor stage (input unit
to counts, the sensitivity, the low-pass's poles where the model has one) and the digitiser (counts,
gain 1, at the rig file's IMU sample rate). ``Stream.remove_sensitivity(inventory)`` gives physical
units; ObsPy's PPSD needs :func:`ppsd_arguments` for the rotation-rate channels.
"""

from __future__ import annotations

import cmath
from pathlib import Path
from typing import Any

from obspy import UTCDateTime, read_inventory
from obspy.core.inventory import (
    Channel,
    Equipment,
    InstrumentSensitivity,
    Inventory,
    Network,
    Response,
    Site,
    Station,
)
from obspy.core.inventory.response import CoefficientsTypeResponseStage, PolesZerosResponseStage
from scipy import signal

from rig.certificate.model import Certificate, ChannelMetadata

COUNT = "count"  # FDSN's unit name of digital counts
_DESCRIPTION = {"rad/s": "rotation rate", "m/s**2": "acceleration"}


class CertificateMetadataError(ValueError):
    """A certificate (or StationXML) cannot give what is asked of it."""


def inventory_of(cert: Certificate) -> Inventory:
    """The Inventory of every connected channel of the certificate's sensor."""
    if not cert.channel_metadata:
        raise CertificateMetadataError(
            f"certificate {cert.number} (schema {cert.schema_version}) has no channel metadata: issue it again")
    net_code, sta_code, loc = cert.item.station.split(".")
    start = UTCDateTime(cert.dates.calibration_start)
    lab = cert.laboratory
    channels = [
        Channel(code=m.channel, location_code=loc, latitude=lab.latitude_deg, longitude=lab.longitude_deg,
                elevation=lab.height_m, depth=0.0, azimuth=m.azimuth, dip=m.dip, sample_rate=m.sample_rate,
                start_date=start, description=_description(cert, m), response=_response(m),
                sensor=Equipment(type="FOG" if m.input_units == "rad/s" else "MEMS accelerometer",
                                 manufacturer=cert.item.manufacturer, model=cert.item.model,
                                 serial_number=cert.item.serial))
        for m in cert.channel_metadata]
    station = Station(code=sta_code, latitude=lab.latitude_deg, longitude=lab.longitude_deg, elevation=lab.height_m,
                      channels=channels, start_date=start, site=Site(name=lab.site), description=lab.site)
    network = Network(code=net_code, stations=[station], description=lab.name)
    return Inventory(networks=[network], source=f"Sixcal certificate {cert.number}")


def _description(cert: Certificate, m: ChannelMetadata) -> str:
    return (f"{m.quantity} in {m.input_units}, certificate {cert.number}. Sensitivity {m.sensitivity:.6g} counts per "
            f"{m.input_units} at {m.sensitivity_frequency:g} Hz: {m.sensitivity_note}. Response: {m.response_note}. "
            f"Orientation: {m.orientation_note}.")


def _response(m: ChannelMetadata) -> Response:
    f0 = m.sensitivity_frequency
    poles: list[complex] = []
    norm = 1.0
    if m.lowpass_corner is not None and m.lowpass_order is not None:
        _, p, _ = signal.buttap(m.lowpass_order)
        poles = [complex(q) * 2.0 * cmath.pi * m.lowpass_corner for q in p]
        # A0 makes the stage's shape 1 at the sensitivity frequency, so its gain is the sensitivity there
        s = 2j * cmath.pi * f0
        for q in poles:
            norm *= abs(s - q)
    # the IMU50 digitises inside the sensor: its analogue signal is not documented, so the sensor stage
    # goes from the input unit to counts and the digitiser stage (gain 1) states the output rate
    sensor = PolesZerosResponseStage(
        stage_sequence_number=1, stage_gain=m.sensitivity, stage_gain_frequency=f0, input_units=m.input_units,
        output_units=COUNT, input_units_description=_DESCRIPTION[m.input_units],
        output_units_description="digital counts", pz_transfer_function_type="LAPLACE (RADIANS/SECOND)",
        normalization_frequency=f0, zeros=[], poles=poles, normalization_factor=norm, name="sensor")
    digitiser = CoefficientsTypeResponseStage(
        stage_sequence_number=2, stage_gain=1.0, stage_gain_frequency=f0, input_units=COUNT, output_units=COUNT,
        cf_transfer_function_type="DIGITAL", numerator=[1.0], denominator=[], decimation_input_sample_rate=
        m.sample_rate, decimation_factor=1, decimation_offset=0, decimation_delay=0.0, decimation_correction=0.0,
        name="digitiser")
    sens = InstrumentSensitivity(value=m.sensitivity, frequency=f0, input_units=m.input_units, output_units=COUNT,
                                 input_units_description=_DESCRIPTION[m.input_units],
                                 output_units_description="digital counts")
    return Response(instrument_sensitivity=sens, response_stages=[sensor, digitiser])


def ppsd_arguments(inventory: Inventory | str | Path, seed_id: str, time: UTCDateTime | None = None) -> dict[str, Any]:
    """ObsPy ``PPSD``'s metadata arguments for channel ``seed_id`` of a certificate's StationXML:
    ``PPSD(tr.stats, **ppsd_arguments(inv, tr.id))``.

    A rotation-rate channel (rad/s) must not be given as ``metadata=inventory``: PPSD takes every
    channel for a seismometer and differentiates, so it returns rotational acceleration, (2πf)² times
    the rate PSD (20 dB a decade). It needs ``special_handling="ringlaser"``, which divides by the
    sensitivity and nothing else; that mode takes the metadata as a plain dict (an Inventory raises a
    TypeError), and ObsPy 1.5 reads poles, zeros and gain from the dict too, so a flat unit response
    goes with the sensitivity. (A low-pass in the response is then not corrected: read such a PSD below
    its corner.) An accelerometer (m/s**2) takes the Inventory as it is: evalresp knows the unit.
    ``time`` picks the epoch when the inventory has several for the channel.
    """
    inv = inventory if isinstance(inventory, Inventory) else read_inventory(str(inventory))
    response = _response_of(inv, seed_id, time)
    sens = response.instrument_sensitivity
    units = (sens.input_units or "").lower() if sens is not None else ""
    if units == "rad/s":
        assert sens is not None
        return {"metadata": {"sensitivity": float(sens.value), "gain": 1.0, "poles": [], "zeros": []},
                "special_handling": "ringlaser"}
    if units == "m/s**2":
        return {"metadata": inv}
    raise CertificateMetadataError(f"{seed_id}: input units {units or 'not stated'!r}; a certificate's channels are "
                                   "in rad/s or m/s**2")


def _response_of(inv: Inventory, seed_id: str, time: UTCDateTime | None) -> Response:
    if time is not None:
        return inv.get_response(seed_id, time)
    net, sta, loc, cha = seed_id.split(".")
    epochs = [c for n in inv.select(network=net, station=sta, location=loc, channel=cha) for s in n for c in s]
    if len(epochs) != 1:
        have = ", ".join(inv.get_contents()["channels"]) or "none"
        what = "no channel" if not epochs else f"{len(epochs)} epochs of the channel (give time)"
        raise CertificateMetadataError(f"{seed_id}: {what} in the inventory (channels: {have})")
    return epochs[0].response
