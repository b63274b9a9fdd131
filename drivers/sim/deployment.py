"""A certified simulated IMU50 deployed in a building: days of recordings with faults on known days.

The unit's own output comes from :class:`drivers.sim.sensor_model.SensorModel` (its scale factors, noise,
comb, bias and temperature coefficients), level on a floor at a heading, in a building whose
temperature follows a daily cycle (:class:`BuildingWorld`). The building adds what a sensor on a floor
sees beside its self-noise: people and machines in the daytime (broadband vibration on the
accelerometers, a little rotation on the gyros) and a tilt that follows the temperature.

Faults (:class:`Fault`) are injected into the counts on known days: a bias step (persistent from its
instant on), a change of scale factor for a day range, a noisy day range (extra white noise), a gap
(hours without data) and a clock fault (timing quality dropped for the day and the time jumping back
at noon, which leaves an overlap). The archive is the SDS layout the recorder writes (STEIM2, 512-byte
records, blockette 1001 timing quality in every record).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Literal

import numpy as np
import obspy

from drivers.base import CHANNELS
from drivers.clock import ManualClock
from drivers.sim.sensor_model import DEG, UG, SensorModel
from drivers.sim.world import Mount, SensorTruth, World

DAY = 86400.0
FaultKind = Literal["bias_step", "scale_factor", "noisy", "gap", "clock"]


@dataclass(frozen=True)
class Fault:
    """One injected fault: on ``channels`` (all six when empty) from day ``first`` to day ``last``
    (0-based, inclusive). ``size``: the bias step in rad/s or m/s², the relative scale-factor change,
    the extra white noise as a multiple of the channel's own, the gap's hours, the clock's jump in
    seconds (negative: back). ``at_hour``: when in its first day it starts (bias step, gap, jump)."""

    kind: FaultKind
    first: int
    last: int
    size: float
    channels: tuple[str, ...] = ()
    at_hour: float = 0.0

    def on(self, day: int) -> bool:
        return self.first <= day <= self.last

    def hits(self, channel: str) -> bool:
        return not self.channels or channel in self.channels


def default_faults(days: int) -> list[Fault]:
    """The standard set of faults for a deployment of ``days`` (at least 8): over a month and more at
    the month's known days, on shorter spans packed into days 1-6 (day 0 and the last day stay clean)."""
    if days < 8:
        raise ValueError(f"the standard faults need a deployment of at least 8 days, not {days}")
    if days >= 30:
        bias, scale, noisy, gap, clock = 4, 8, (13, 19), 23, 26
    else:
        bias, scale, noisy, gap, clock = 1, 2, (3, 4), 5, 6
    return [
        Fault("bias_step", bias, bias, 1e-3 * 9.80665, ("HNX",), at_hour=13.3),  # 1 mg
        Fault("scale_factor", scale, scale, 0.005, ("HJZ",)),
        Fault("noisy", noisy[0], noisy[1], 3.0, ("HJY",)),
        Fault("gap", gap, gap, 3.0, at_hour=2.0),
        Fault("clock", clock, clock, -2.0, at_hour=12.0),
    ]


@dataclass
class Building:
    """The building around the sensor: its temperature cycle and what it adds to the recordings."""

    mean_c: float = 20.0
    daily_amplitude_k: float = 1.5  # half the peak-to-peak daily swing
    warmest_hour: float = 15.0
    weekly_amplitude_k: float = 0.5
    #: extra broadband vibration in the daytime (07-19 h), one-sided ASD
    day_accel_ug_sqrt_hz: float = 3.0
    night_accel_ug_sqrt_hz: float = 0.5
    day_rotation_rad_s_sqrt_hz: float = 1.5e-7
    tilt_rad_per_k: float = 2e-6  # the floor tilts about the sensor's Y axis with the temperature
    day_hours: tuple[float, float] = (7.0, 19.0)

    def temperature_c(self, t: np.ndarray | float) -> np.ndarray:
        hours = (np.asarray(t, dtype=np.float64) % DAY) / 3600.0
        days = np.asarray(t, dtype=np.float64) / DAY
        return (self.mean_c + self.daily_amplitude_k * np.cos(2 * math.pi * (hours - self.warmest_hour) / 24.0)
                + self.weekly_amplitude_k * np.sin(2 * math.pi * days / 7.0))


class BuildingWorld(World):
    """The simulated world of a deployed unit: no table, no heater; the sensor's temperature is the
    building's."""

    def __init__(self, clock: ManualClock, truth: SensorTruth, building: Building, **kwargs: float) -> None:
        super().__init__(clock, truth, **kwargs)  # type: ignore[arg-type]
        self.building = building

    def chamber_c(self, t: float | None = None) -> float:
        return float(self.building.temperature_c(self.clock.now() if t is None else t))

    def sensor_c(self, t: float | None = None) -> float:
        return self.chamber_c(t)


@dataclass
class Deployment:
    """What to simulate: the unit, where it stands, for how long, at which rate, with which faults."""

    truth: SensorTruth
    start: datetime
    days: int = 30
    sample_rate: float = 10.0
    latitude_deg: float = 48.1623
    gravity: float = 9.80782
    heading_deg: float = 30.0
    network: str = "XX"
    station: str = "I0083"
    location: str = "00"
    seed: int = 1
    timing_quality: int = 100  # of a healthy day
    clock_fault_quality: int = 10
    building: Building = field(default_factory=Building)
    faults: list[Fault] = field(default_factory=list)


def sds_file(root: Path, net: str, sta: str, loc: str, cha: str, day: datetime) -> Path:
    """SDS: YEAR/NET/STA/CHAN.D/NET.STA.LOC.CHAN.D.YEAR.DOY."""
    doy = day.timetuple().tm_yday
    return root / f"{day.year}" / net / sta / f"{cha}.D" / f"{net}.{sta}.{loc}.{cha}.D.{day.year}.{doy:03d}"


def _day_mask(hours: np.ndarray, b: Building) -> np.ndarray:
    lo, hi = b.day_hours
    return (hours >= lo) & (hours < hi)


def _building_counts(dep: Deployment, model: SensorModel, t: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """What the building adds to each channel (counts, float): vibration by time of day, tilt."""
    b = dep.building
    fs = dep.sample_rate
    hours = (t % DAY) / 3600.0
    day = _day_mask(hours, b)
    acc_asd = np.where(day, b.day_accel_ug_sqrt_hz, b.night_accel_ug_sqrt_hz) * UG
    rot_asd = np.where(day, b.day_rotation_rad_s_sqrt_hz, 0.0)
    sf = model.sensitivity_matrices()
    scale = np.concatenate([np.diag(sf[0]), np.diag(sf[1])])
    out = rng.standard_normal((t.size, 6))
    out[:, :3] *= (rot_asd * math.sqrt(fs / 2.0))[:, None]
    out[:, 3:] *= (acc_asd * math.sqrt(fs / 2.0))[:, None]
    tilt = b.tilt_rad_per_k * (b.temperature_c(t) - b.mean_c)
    out[:, 3] -= dep.gravity * tilt  # a tilt about Y lowers X (drivers.sim.world.World.gravity_sensor)
    return out * scale[None, :]


def _inject(dep: Deployment, model: SensorModel, day: int, t: np.ndarray, counts: np.ndarray,
            rng: np.random.Generator) -> np.ndarray:
    """The day's counts with its value faults (bias step, scale factor, noise) applied."""
    out = counts.astype(np.float64)
    sf = np.concatenate([np.diag(m) for m in model.sensitivity_matrices()])
    sigma = model.white_sigma(dep.building.mean_c) * sf
    day0 = t[0] - (t[0] % DAY)
    for f in dep.faults:
        for i, ch in enumerate(CHANNELS):
            if not f.hits(ch):
                continue
            if f.kind == "bias_step" and day >= f.first:  # a step stays
                since = t >= (day0 + f.at_hour * 3600.0 if day == f.first else -math.inf)
                out[since, i] += f.size * sf[i]
            elif f.kind == "scale_factor" and f.on(day):
                out[:, i] *= 1.0 + f.size
            elif f.kind == "noisy" and f.on(day):
                out[:, i] += rng.standard_normal(t.size) * sigma[i] * f.size
    # quantised with the rounding carried from sample to sample, as the instrument's integrating output
    # is (drivers.sim.sensor_model): a change of a fraction of a count per sample stays in the sums
    total = np.rint(np.cumsum(out, axis=0))
    return np.diff(total, axis=0, prepend=0.0).astype(np.int32)


def _pieces(dep: Deployment, day: int, t0: float, n: int) -> list[tuple[float, slice]]:
    """(start time, samples) of the traces a day is written as: one, or around a gap, or either side
    of a clock jump (the second starting ``size`` seconds off where it should)."""
    fs = dep.sample_rate
    pieces = [(t0, slice(0, n))]
    for f in dep.faults:
        if not f.on(day):
            continue
        k = int(round(f.at_hour * 3600.0 * fs))
        if f.kind == "gap":
            m = int(round(f.size * 3600.0 * fs))
            pieces = [(t0, slice(0, k)), (t0 + (k + m) / fs, slice(k + m, n))]
        elif f.kind == "clock":
            pieces = [(t0, slice(0, k)), (t0 + k / fs + f.size, slice(k, n))]
    return pieces


def simulate(dep: Deployment, root: str | Path, *, progress: Callable[[int], None] | None = None) -> list[Path]:
    """Write the deployment's SDS archive under ``root``; returns the files written."""
    root = Path(root)
    start = dep.start.replace(hour=0, minute=0, second=0, microsecond=0, tzinfo=UTC)
    t_start = start.timestamp()
    clock = ManualClock(t_start)
    world = BuildingWorld(clock, dep.truth, dep.building, latitude_deg=dep.latitude_deg, gravity=dep.gravity,
                          seed=dep.seed)
    world.mount = Mount(setup="pier", heading_deg=dep.heading_deg)
    model = SensorModel(dep.truth, world, sample_rate=dep.sample_rate, seed=dep.seed, t0=t_start)
    rng = np.random.default_rng([dep.seed, 28])
    fs = dep.sample_rate
    n_day = int(round(DAY * fs))
    chunk = int(round(3600.0 * fs))
    written: list[Path] = []
    for day in range(dep.days):
        t0 = t_start + day * DAY
        parts = []
        for k in range(0, n_day, chunk):
            counts, _ = model.generate(min(chunk, n_day - k))
            parts.append(counts)
        counts = np.concatenate(parts)
        t = t0 + np.arange(n_day) / fs
        building = _building_counts(dep, model, t, rng)
        counts = _inject(dep, model, day, t, counts + building, rng)
        clock_fault = any(f.kind == "clock" and f.on(day) for f in dep.faults)
        quality = dep.clock_fault_quality if clock_fault else dep.timing_quality
        written += _write_day(dep, root, datetime.fromtimestamp(t0, tz=UTC), _pieces(dep, day, t0, n_day), counts,
                              quality)
        if progress is not None:
            progress(day)
    return written


def _write_day(dep: Deployment, root: Path, day: datetime, pieces: Sequence[tuple[float, slice]],
               counts: np.ndarray, quality: int) -> list[Path]:
    out = []
    for i, ch in enumerate(CHANNELS):
        if not dep.truth.connected.get(ch, True):
            continue
        st = obspy.Stream([
            obspy.Trace(data=np.ascontiguousarray(counts[sl, i]), header={
                "network": dep.network, "station": dep.station, "location": dep.location, "channel": ch,
                "sampling_rate": dep.sample_rate, "starttime": obspy.UTCDateTime(ts),
                "mseed": {"blkt1001": {"timing_quality": quality}}})
            for ts, sl in pieces if sl.stop > sl.start])
        path = sds_file(root, dep.network, dep.station, dep.location, ch, day)
        path.parent.mkdir(parents=True, exist_ok=True)
        st.write(str(path), format="MSEED", encoding="STEIM2", reclen=512)
        out.append(path)
    return out


def gyro_bias_rad_s(deg_h: float) -> float:
    """deg/h → rad/s."""
    return deg_h * DEG / 3600.0
