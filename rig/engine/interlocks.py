"""Interlocks: conditions watched all the time while a procedure runs, each with a configured reaction."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

from rig.config import Safety
from rig.engine.storage import format_bytes


@dataclass(frozen=True)
class Trip:
    """An interlock that tripped: which, why, and what the engine must do."""

    name: str  # over_temperature, disagreement, imu_stall, instrument_lost, disk_space
    message: str
    reaction: str  # pause or abort


@dataclass
class Conditions:
    """The latest readings the interlocks judge."""

    now: float
    controller_c: float | None = None
    thermometer_c: float | None = None
    last_imu_frame: float | None = None
    imu_expected: bool = False
    lost_instrument: str | None = None
    free_disk: float | None = None  # bytes free on the runs directory's file system
    data_dir: str = ""  # where that is, for the message


#: the interlocks that judge temperature readings
TEMPERATURE_INTERLOCKS = ("over_temperature", "disagreement")
#: readings are taken every reading interval; none for this many intervals is a missed one. Not
#: sooner: a reading may wait its instrument's timeout (the multimeter's 3 s), which is no outage
MISSED_AFTER_INTERVALS = 1.5


@dataclass
class ReadingWatch:
    """When each temperature-reading instrument was last read, and those the interlocks are blind to.

    The blind time of an instrument counts from when its missed reading was due (one interval after
    the last) until the next reading comes.
    """

    interval: float
    last: dict[str, float] = field(default_factory=dict)
    blind: dict[str, float] = field(default_factory=dict)  # instrument -> since when

    def start(self, instruments: Iterable[str], now: float) -> None:
        """Watch ``instruments`` from ``now`` (a first reading is due an interval later)."""
        for name in instruments:
            self.last.setdefault(name, now)

    def read(self, instrument: str, now: float) -> float | None:
        """A reading of ``instrument`` came at ``now``; the seconds the interlocks were blind to it, if they were."""
        self.last[instrument] = now
        since = self.blind.pop(instrument, None)
        return None if since is None else now - since

    def overdue(self, now: float) -> list[tuple[str, float]]:
        """The instruments the interlocks became blind to by ``now``, with when the missed reading was due."""
        out = []
        for name, last in self.last.items():
            if name not in self.blind and now - last > MISSED_AFTER_INTERVALS * self.interval:
                self.blind[name] = last + self.interval
                out.append((name, self.blind[name]))
        return out


def check(safety: Safety, c: Conditions) -> list[Trip]:
    """Every interlock that is tripped under conditions ``c``."""
    stall = safety.imu_stall_timeout
    trips: list[Trip] = []
    temps = [t for t in (c.controller_c, c.thermometer_c) if t is not None]
    if temps and max(temps) > safety.max_chamber_temperature:
        trips.append(Trip("over_temperature",
                          f"chamber at {max(temps):.2f} degC, above the limit {safety.max_chamber_temperature:g} degC",
                          safety.over_temperature.reaction))
    if c.controller_c is not None and c.thermometer_c is not None:
        diff = abs(c.controller_c - c.thermometer_c)
        if diff > safety.max_disagreement:
            trips.append(Trip("disagreement",
                              f"controller {c.controller_c:.2f} degC and thermometer {c.thermometer_c:.2f} degC "
                              f"differ by {diff:.2f} K (limit {safety.max_disagreement:g} K)",
                              safety.disagreement.reaction))
    if c.imu_expected and c.last_imu_frame is not None and c.now - c.last_imu_frame > stall:
        trips.append(Trip("imu_stall",
                          f"no IMU frame for {c.now - c.last_imu_frame:.1f} s (limit {stall:g} s)",
                          safety.imu_stall.reaction))
    if c.lost_instrument:
        trips.append(Trip("instrument_lost", c.lost_instrument, safety.instrument_lost.reaction))
    if c.free_disk is not None and safety.min_free_disk > 0 and c.free_disk < safety.min_free_disk:
        trips.append(Trip("disk_space",
                          f"{format_bytes(c.free_disk)} free for {c.data_dir or 'the run'}, below "
                          f"{format_bytes(safety.min_free_disk)} (safety.min_free_disk)",
                          safety.disk_space.reaction))
    return trips
