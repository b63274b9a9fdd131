"""The rig's safety limits and the interlocks the engine watches during a run."""

from __future__ import annotations

from typing import Literal

from pydantic import model_validator

from rig.config_types import (
    Length,
    NonNegativeDataSize,
    PlausibleTemperature,
    PositiveDuration,
    PositiveTemperatureDifference,
    Strict,
)


class Interlock(Strict):
    """A continuously watched condition and what the engine does when it trips."""

    reaction: Literal["pause", "abort"] = "abort"


class Safety(Strict):
    """Limits no procedure may exceed, and the interlocks the engine watches."""

    max_chamber_temperature: PlausibleTemperature = 55.0
    min_chamber_temperature: PlausibleTemperature = 5.0
    max_disagreement: PositiveTemperatureDifference = 3.0
    table_travel_min: Length = -10e-3
    table_travel_max: Length = 10e-3
    imu_stall_timeout: PositiveDuration = 2.0
    # free space the runs directory's file system must keep: a run does not start below it, and the
    # disk_space interlock trips when a run brings it there (0: not watched)
    min_free_disk: NonNegativeDataSize = 200e6
    over_temperature: Interlock = Interlock(reaction="abort")
    disagreement: Interlock = Interlock(reaction="pause")
    imu_stall: Interlock = Interlock(reaction="abort")
    instrument_lost: Interlock = Interlock(reaction="pause")
    disk_space: Interlock = Interlock(reaction="pause")

    @model_validator(mode="after")
    def _ordered(self) -> Safety:
        if self.min_chamber_temperature >= self.max_chamber_temperature:
            raise ValueError("min_chamber_temperature must be below max_chamber_temperature")
        if self.table_travel_min >= self.table_travel_max:
            raise ValueError("table_travel_min must be below table_travel_max")
        return self
