"""How the simulated sensor sits on the rig (:class:`Mount`) and the rotations from the level frame into
its frame: rolled and pitched for multi-position recordings, then set down a little off level."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

Setup = Literal["tilt_lever", "tilt_direct", "vertical", "pier"]


@dataclass
class Mount:
    """How the sensor sits on the rig right now.

    ``setup``: ``tilt_lever`` (bridge on the rolling lever, θ = arcsin(a·z/L)), ``tilt_direct`` (bridge
    on the table, a = 1), ``vertical`` (sensor on the table: it moves up and down, no tilt), ``pier``
    (level on the pier at ``heading_deg``: the table does not move it).
    ``axis``: the sensor axis the tilt acts about (``X``, ``Y``, ``Z``); ``sign``: position 1 (+1) or
    position 2 (-1, turned by 180°). ``misalignment_rad`` leaks a little of the tilt into the next axis.
    ``roll_deg``: the sensor turned about its own X axis before it is set down (90: on its side, Y up),
    for multi-position earth-rate recordings; 0 (level) for every table set-up. ``pitch_deg``: then
    turned about its (rolled) Y axis (-90: X up, 90: X down).
    """

    setup: Setup = "tilt_lever"
    axis: Literal["X", "Y", "Z"] = "Y"
    sign: int = 1
    misalignment_rad: float = 2e-3
    heading_deg: float = 30.0
    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    level_x_rad: float = 0.0  # how far this placement is off level: a small turn about X, then Y
    level_y_rad: float = 0.0
    yaw_rad: float = 0.0  # how far this placement is turned from the heading it states (about the vertical)


def rolled(mount: Mount, v: np.ndarray) -> np.ndarray:
    """Vectors (n, 3) of the level frame expressed in the frame of the sensor rolled by ``mount`` about X, then
    pitched about its rolled Y."""
    out = v
    if mount.roll_deg != 0.0:
        r = math.radians(mount.roll_deg)
        c, s = math.cos(r), math.sin(r)
        out = v.copy()
        out[:, 1] = c * v[:, 1] + s * v[:, 2]
        out[:, 2] = -s * v[:, 1] + c * v[:, 2]
    if mount.pitch_deg != 0.0:
        p = math.radians(mount.pitch_deg)
        c, s = math.cos(p), math.sin(p)
        before = out
        out = before.copy()
        out[:, 0] = c * before[:, 0] - s * before[:, 2]
        out[:, 2] = s * before[:, 0] + c * before[:, 2]
    return out


def placed(mount: Mount, v: np.ndarray) -> np.ndarray:
    """Vectors (n, 3) in the frame of a sensor placed off level by the mount's small tilts about X
    and Y (v − δ × v, first order: a few mrad at most)."""
    dx, dy = mount.level_x_rad, mount.level_y_rad
    if dx == 0.0 and dy == 0.0:
        return v
    return v - np.cross(np.array([dx, dy, 0.0])[None, :], v)
