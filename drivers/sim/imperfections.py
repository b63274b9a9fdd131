"""The simulated rig's imperfections: every quantity the rig file states with a tolerance, drawn per seed.

A real rig is never its drawing: the bridge is not exactly 405 mm, the lever not exactly 1/3, the
table's stroke not exactly what the gauge says, the pier's mark not exactly at its heading. The rig
file states each with a tolerance; the simulated world takes a value drawn from that tolerance's
distribution, once per run (the same for a resumed run: the rig did not change because a process
died), while the analysis sees only what the rig file states. That is what makes the simulated rig a
test of the uncertainty budgets and not only of the arithmetic (``bench/bench_coverage.py``).

Who states the tolerances is the caller's business (the rig passes them from its rig file); this
module only draws.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

Distribution = Literal["rectangular", "normal"]


@dataclass(frozen=True)
class Tolerance:
    """A stated value and how far the truth may lie from it: the half-width of a rectangular
    distribution, or the standard deviation of a normal one."""

    value: float
    width: float = 0.0
    distribution: Distribution = "rectangular"

    def draw(self, rng: np.random.Generator) -> float:
        """One true value."""
        if self.width == 0.0:
            return self.value
        if self.distribution == "normal":
            return float(self.value + rng.normal(0.0, self.width))
        return float(self.value + rng.uniform(-self.width, self.width))


@dataclass(frozen=True)
class RigTolerances:
    """What a rig file states, with tolerances (lengths in mm, angles in degrees, as the world takes them).

    ``step_scale``: the table's stroke against its gauge, relative (the gauge tolerance over the
    tilt step: a systematic error of every move); ``step_repeatability_mm``: the real stroke's
    variation from move to move (σ, independent per move); ``time_base``: the IMU oscillator's
    relative error; ``heading_deg``: the error of the pier's heading mark (added to every heading a
    mount states); ``levelling_deg``: how far each placement of the sensor may be off level, about
    each horizontal axis; ``alignment_deg``: how far a placement on the tilt bridge may be turned
    about the vertical from the tilt axis; ``placement_deg``: how far a placement on the pier may be
    turned from the heading it states; ``probe_offset_c``: the multimeter probe's error."""

    lever: Tolerance = Tolerance(1.0 / 3.0)
    bridge_length_mm: Tolerance = Tolerance(405.0)
    step_scale: Tolerance = Tolerance(1.0)
    step_repeatability_mm: float = 0.0
    time_base: Tolerance = Tolerance(1.0)
    latitude_deg: Tolerance = Tolerance(48.1623)
    heading_deg: Tolerance = Tolerance(0.0)
    levelling_deg: float = 0.0
    alignment_deg: float = 0.0
    placement_deg: float = 0.0
    gravity: Tolerance = Tolerance(9.80782)
    probe_offset_c: Tolerance = Tolerance(0.0)


@dataclass
class RigImperfections:
    """The true values of one simulated rig (drawn by :func:`draw`), and the generator that draws the
    per-placement ones (levelling, alignment: each time the operator sets the sensor down)."""

    lever: float
    bridge_length_mm: float
    step_scale: float
    step_repeatability_mm: float
    time_base: float
    latitude_deg: float
    heading_offset_deg: float
    gravity: float
    probe_offset_c: float
    levelling_rad: float
    alignment_rad: float
    placement_rad: float = 0.0
    rng: np.random.Generator = field(repr=False, compare=False, default_factory=lambda: np.random.default_rng(0))

    def placement(self, pier: bool = False) -> tuple[float, float, float]:
        """A new placement of the sensor: (tilt about X, tilt about Y, turn about Z), rad; on the pier
        (by heading) or on the tilt bridge (against its fence)."""
        lv, al = self.levelling_rad, self.placement_rad if pier else self.alignment_rad
        return (float(self.rng.uniform(-lv, lv)) if lv else 0.0, float(self.rng.uniform(-lv, lv)) if lv else 0.0,
                float(self.rng.uniform(-al, al)) if al else 0.0)

    def step_error_mm(self) -> float:
        """The real stroke's deviation for one move (on top of the systematic ``step_scale``)."""
        s = self.step_repeatability_mm
        return float(self.rng.normal(0.0, s)) if s > 0 else 0.0


def draw(tol: RigTolerances, seed: int | None) -> RigImperfections:
    """The true rig for ``seed``; ``None`` gives the rig exactly as stated (no imperfection)."""
    if seed is None:
        return RigImperfections(
            lever=tol.lever.value, bridge_length_mm=tol.bridge_length_mm.value, step_scale=tol.step_scale.value,
            step_repeatability_mm=0.0, time_base=tol.time_base.value, latitude_deg=tol.latitude_deg.value,
            heading_offset_deg=tol.heading_deg.value, gravity=tol.gravity.value,
            probe_offset_c=tol.probe_offset_c.value, levelling_rad=0.0, alignment_rad=0.0,
        )
    rng = np.random.default_rng([seed, 0x1A7])
    return RigImperfections(
        lever=tol.lever.draw(rng), bridge_length_mm=tol.bridge_length_mm.draw(rng),
        step_scale=tol.step_scale.draw(rng), step_repeatability_mm=tol.step_repeatability_mm,
        time_base=tol.time_base.draw(rng), latitude_deg=tol.latitude_deg.draw(rng),
        heading_offset_deg=tol.heading_deg.draw(rng), gravity=tol.gravity.draw(rng),
        probe_offset_c=tol.probe_offset_c.draw(rng), levelling_rad=math.radians(tol.levelling_deg),
        alignment_rad=math.radians(tol.alignment_deg), placement_rad=math.radians(tol.placement_deg),
        rng=np.random.default_rng([seed, 0x1A8]),
    )
