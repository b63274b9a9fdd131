"""Where each sensing axis points, from the mountings the runs recorded: the StationXML's azimuth and dip.

One right-handed frame, the simulated world's (``drivers/sim/world.py``): set down level, X points at
the heading ψ (clockwise from north), Y at ψ − 90° and Z up, so Z = X × Y; a roll turns the sensor
about its own X before it is set down (−90°: Y down, Z towards ψ − 90°). Azimuth and dip are SEED's:
clockwise from north, and down from the horizontal (up is −90°); a rotation-rate channel's direction
is its axis of positive rotation by the right-hand rule.

Only a placement on the pier has a heading (the procedure's ``heading``, journalled in its ``setup``
event): the rig file states none for the tilt bridge or the step table, so there only the dips are
known. When the runs mount the sensor in several orientations, the certificate states the one of its
earth reference (the placement in force while a recording its earth-rotation or gravity results came
from was made), or no orientation at all.
"""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Sequence
from dataclasses import dataclass

from rig.engine.events import Analysis, JournalEvent, SegmentStart, Setup
from rig.methods.registry import contributing

AXES = ("X", "Y", "Z")
CONVENTION = ("right-handed sensor frame (Z = X × Y; level: X at the heading, Y 90° anticlockwise of it, Z up); "
              "azimuth clockwise from north, dip down from the horizontal (up: −90°); a rotation-rate channel "
              "points along its axis of positive rotation (right-hand rule)")
#: the analyses whose recordings are the earth reference (one orientation, level on the pier)
EARTH_METHODS = contributing("earth_reference")


@dataclass(frozen=True)
class Direction:
    """One sensing axis: azimuth (None: not recorded) and dip, degrees."""

    azimuth: float | None
    dip: float


def axis_directions(heading_deg: float, roll_deg: float = 0.0) -> dict[str, Direction]:
    """The directions of X, Y, Z of a sensor rolled by ``roll_deg`` about X and set down with X at
    ``heading_deg`` (the frame of ``drivers/sim/world.py``)."""
    psi, r = math.radians(heading_deg), math.radians(roll_deg)
    # the level frame in east-north-up
    x = (math.sin(psi), math.cos(psi), 0.0)
    y = (-math.cos(psi), math.sin(psi), 0.0)
    z = (0.0, 0.0, 1.0)
    c, s = math.cos(r), math.sin(r)
    rolled_y = tuple(c * a + s * b for a, b in zip(y, z, strict=True))
    rolled_z = tuple(-s * a + c * b for a, b in zip(y, z, strict=True))
    return {"X": _direction(x), "Y": _direction(rolled_y), "Z": _direction(rolled_z)}


def _direction(v: Sequence[float]) -> Direction:
    east, north, up = v
    dip = -math.degrees(math.asin(max(-1.0, min(1.0, up))))
    dip = round(dip, 9) + 0.0  # + 0.0: no "-0.0" in the StationXML
    if math.hypot(east, north) < 1e-9:  # vertical: the azimuth is conventionally 0
        return Direction(0.0, dip)
    return Direction(round(math.degrees(math.atan2(east, north)) % 360.0, 9) % 360.0 + 0.0, dip)


@dataclass(frozen=True)
class Placement:
    """A mounting one run recorded (its ``setup`` event)."""

    run_id: str
    setup: str
    axis: str
    position: int
    heading_deg: float | None
    roll_deg: float

    @classmethod
    def of(cls, run_id: str, ev: Setup) -> Placement:
        return cls(run_id, ev.setup, ev.axis, ev.position, ev.heading_deg, ev.roll_deg)

    def directions(self) -> dict[str, Direction]:
        """Each axis' direction as far as the mounting tells it."""
        if self.setup == "pier" and self.heading_deg is not None:
            return axis_directions(self.heading_deg, self.roll_deg)
        if self.setup == "vertical" and self.axis[-1] == "X":  # standing on its end, X up
            return {"X": Direction(0.0, -90.0), "Y": Direction(None, 0.0), "Z": Direction(None, 0.0)}
        # level on the bridge or the step table, turned the way the bridge lies: no heading recorded
        level = axis_directions(0.0, self.roll_deg)
        return {a: d if d.dip in (90.0, -90.0) else Direction(None, d.dip) for a, d in level.items()}

    def describe(self) -> str:
        if self.setup == "pier":
            how = "level on the pier" if self.roll_deg == 0 else f"on the pier, rolled {self.roll_deg:g}° about X"
            heading = "no heading" if self.heading_deg is None else f"X at {self.heading_deg:g}° from north"
            return f"{how}, {heading}"
        where = {"tilt_lever": "on the tilt bridge", "tilt_direct": "on the bridge on the table",
                 "vertical": f"standing on the step table, {self.axis[-1]} up"}.get(self.setup, self.setup)
        if self.setup != "vertical":
            where += f", {self.axis} along the tilt axis"
        return f"{where}, position {self.position}"


@dataclass(frozen=True)
class Orientation:
    """The orientation a certificate states: per axis (None: none stated), and the mounting it is."""

    directions: dict[str, Direction] | None
    note: str


def earth_reference_placements(run_id: str, events: Sequence[JournalEvent]) -> list[Placement]:
    """The placements in force when the recordings of the run's earth-rotation and gravity results began."""
    patterns = [str(ev.result["segments"]) for ev in events
                if isinstance(ev, Analysis) and ev.method in EARTH_METHODS and ev.status == "ok"
                and ev.result and ev.result.get("segments")]
    out: list[Placement] = []
    current: Placement | None = None
    for ev in events:
        if isinstance(ev, Setup):
            current = Placement.of(run_id, ev)
        elif isinstance(ev, SegmentStart) and current is not None and current not in out \
                and any(fnmatch.fnmatchcase(ev.label, p) for p in patterns):
            out.append(current)
    return out


def certificate_orientation(runs: Sequence[tuple[str, Sequence[JournalEvent]]], tolerances: str) -> Orientation:
    """The orientation of the sensor the certificate's runs ``(run_id, journal events)`` recorded.

    The earth reference's placement if the runs recorded one (all of them alike), else the one
    mounting all the runs share; else none. ``tolerances`` qualifies a heading (the pier mark's and
    the placement's tolerances).
    """
    earth = [p for run_id, events in runs for p in earth_reference_placements(run_id, events)]
    placements = [Placement.of(run_id, ev) for run_id, events in runs for ev in events if isinstance(ev, Setup)]
    chosen, why = (earth, "as placed for the earth reference") if earth else (placements, "as mounted")
    if not chosen:
        return Orientation(None, "orientation not stated: the runs record no mounting of the sensor")
    if len({_key(p) for p in chosen}) > 1:
        where = "; ".join(dict.fromkeys(f"{p.describe()} (run {p.run_id})" for p in chosen))
        return Orientation(None, f"orientation not stated: the runs mount the sensor in several orientations "
                                 f"({where})")
    p = chosen[0]
    dirs = p.directions()
    note = f"{why} (run {', '.join(dict.fromkeys(q.run_id for q in chosen))}): {p.describe()}"
    if p.setup == "pier" and p.heading_deg is not None:
        note += f", the procedure's heading ({tolerances})"
    if any(d.azimuth is None for d in dirs.values()):
        note += "; the horizontal axes' azimuths are not recorded (the rig file gives this set-up no heading)"
    return Orientation(dirs, f"{note}; {CONVENTION}")


def _key(p: Placement) -> tuple[tuple[str, float | None, float], ...]:
    return tuple((a, d.azimuth, d.dip) for a, d in sorted(p.directions().items()))
