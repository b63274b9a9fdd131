"""The orientations of a multi-position recording on the pier, and vectors of the level frame seen in
the sensor frame.

The sensor frame is right-handed, Z up when level; level at heading ψ, X points ψ clockwise from
north and Y to ψ − 90°. An orientation is that level frame rolled by ρ about X, then pitched by θ
about the rolled Y: +ρ raises Y (ρ = 90°: Y up), +θ lowers X (θ = −90°: X up). A *face* names the
sensor axis that points up, the way an operator sets the sensor down on one of its six faces.

A segment label carries its orientation, so an analysis of the recording needs nothing else:
``.../h<heading>/r<roll>`` (``/p<pitch>`` after it where pitched) or ``.../h<heading>/<face>``.
"""

from __future__ import annotations

import math
import re

import numpy as np
from pydantic import BaseModel

from analysis.faces import FACES
from analysis.io import AnalysisInputError

_ANGLES = re.compile(r"/h(?P<h>-?\d+(?:\.\d+)?)/r(?P<r>-?\d+(?:\.\d+)?)(?:/p(?P<p>-?\d+(?:\.\d+)?))?(?:/|$)")
_FACE = re.compile(r"/h(?P<h>-?\d+(?:\.\d+)?)/(?P<f>[XYZ](?:up|down))(?:/|$)")


class Orientation(BaseModel):
    """One position of a multi-position recording."""

    label: str
    heading_deg: float
    roll_deg: float = 0.0
    pitch_deg: float = 0.0

    @property
    def key(self) -> tuple[float, float, float]:
        return (self.heading_deg, self.roll_deg, self.pitch_deg)


def orientation_of(label: str) -> Orientation:
    """The orientation a segment label carries (see the module's docstring)."""
    if (m := _FACE.search(label)) is not None:
        roll, pitch = FACES[m["f"]]
        return Orientation(label=label, heading_deg=float(m["h"]), roll_deg=roll, pitch_deg=pitch)
    if (m := _ANGLES.search(label)) is not None:
        return Orientation(label=label, heading_deg=float(m["h"]), roll_deg=float(m["r"]),
                           pitch_deg=float(m["p"] or 0.0))
    raise AnalysisInputError(f"segment {label!r} names no orientation (expected '.../h<heading>/r<roll>' "
                             f"or '.../h<heading>/<face>' with a face of {', '.join(FACES)})")


def in_sensor_frame(v: np.ndarray, roll_deg: float, pitch_deg: float, tilt_x: float = 0.0,
                    tilt_y: float = 0.0) -> np.ndarray:
    """A vector of the level frame at the sensor's heading (X, Y, Z of the sensor set down level)
    in the frame of the sensor rolled and pitched so; ``tilt_x``, ``tilt_y``: the placement's small
    levelling errors (rad), first order."""
    c, s = math.cos(math.radians(roll_deg)), math.sin(math.radians(roll_deg))
    w = np.array([v[0], c * v[1] + s * v[2], -s * v[1] + c * v[2]])
    c, s = math.cos(math.radians(pitch_deg)), math.sin(math.radians(pitch_deg))
    w = np.array([c * w[0] - s * w[2], w[1], s * w[0] + c * w[2]])
    return w - np.cross(np.array([tilt_x, tilt_y, 0.0]), w)
