"""The StationXML orientation from the recorded mountings (rig/certificate/orientation.py): right-handed,
the world's frame (drivers/sim/world.py), the earth reference's placement where the runs have several."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rig.certificate.orientation import Direction, axis_directions, certificate_orientation
from rig.engine.events import Analysis, JournalEvent, SegmentStart, Setup


def _vector(d: Direction) -> np.ndarray:
    """East-north-up unit vector of a SEED azimuth and dip."""
    az, dip = math.radians(d.azimuth or 0.0), math.radians(d.dip)
    return np.array([math.cos(dip) * math.sin(az), math.cos(dip) * math.cos(az), -math.sin(dip)])


@pytest.mark.parametrize(("heading", "roll"), [(0.0, 0.0), (30.0, 0.0), (120.0, 0.0), (270.0, -90.0), (45.0, 90.0)])
def test_the_triad_is_right_handed_as_the_world_frames_it(heading, roll):
    d = axis_directions(heading, roll)
    x, y, z = (_vector(d[a]) for a in "XYZ")
    assert np.allclose(np.cross(x, y), z, atol=1e-9)
    assert d["X"] == Direction(heading % 360.0, 0.0)


def test_x_north_z_up_puts_y_west_and_the_side_position_points_z_south():
    level = axis_directions(0.0)
    assert level["Y"] == Direction(270.0, 0.0) and level["Z"] == Direction(0.0, -90.0)
    # earth_multiposition.yaml: rolled -90 degrees about X at heading 270, Y down and Z south
    side = axis_directions(270.0, -90.0)
    assert side["Y"].dip == 90.0 and side["Z"] == Direction(180.0, 0.0)


def _setup(ts: float, setup: str, axis: str = "HJY", position: int = 1, heading: float = 0.0,
           roll: float = 0.0) -> Setup:
    return Setup(ts=ts, utc="", simulated=True, setup=setup, axis=axis, position=position, heading_deg=heading,
                 roll_deg=roll)


def _earth(ts: float, label: str) -> list[JournalEvent]:
    return [SegmentStart(ts=ts, utc="", label=label),
            Analysis(ts=ts + 1, utc="", method="earth-rotation", status="ok", result={"segments": label})]


def test_the_earth_references_placement_is_stated_when_the_runs_mount_the_sensor_several_ways():
    tilt = [_setup(1, "tilt_lever", position=1), _setup(2, "tilt_lever", position=2)]
    run = [*tilt, _setup(3, "pier", heading=30.0), *_earth(4, "earth/stream1"), _setup(9, "vertical", axis="HNX")]
    o = certificate_orientation([("r1", run)], "tolerances")
    assert o.directions == axis_directions(30.0)
    assert "as placed for the earth reference (run r1): level on the pier, X at 30° from north" in o.note
    assert "right-handed" in o.note


def test_without_an_earth_reference_the_bridge_gives_the_dips_and_several_set_ups_give_none():
    tilt = [_setup(1, "tilt_lever", position=1), _setup(2, "tilt_lever", position=2)]
    o = certificate_orientation([("r1", tilt)], "")
    assert o.directions == {"X": Direction(None, 0.0), "Y": Direction(None, 0.0), "Z": Direction(0.0, -90.0)}
    assert "azimuths are not recorded" in o.note
    o = certificate_orientation([("r1", tilt), ("r2", [_setup(5, "vertical", axis="HNX")])], "")
    assert o.directions is None and "several orientations" in o.note
    assert "standing on the step table, X up" in o.note
    o = certificate_orientation([("r1", [])], "")
    assert o.directions is None and "no mounting" in o.note


def test_two_earth_references_at_different_headings_state_no_orientation():
    a = [_setup(1, "pier", heading=30.0), *_earth(2, "earth/stream1")]
    b = [_setup(1, "pier", heading=90.0), *_earth(2, "earth/stream1")]
    o = certificate_orientation([("r1", a), ("r2", b)], "")
    assert o.directions is None and "X at 30°" in o.note and "X at 90°" in o.note
