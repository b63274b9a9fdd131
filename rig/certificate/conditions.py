"""The conditions of each result (ISO/IEC 17025 7.8.4.1 a): the temperature at the sensor while the
result's segments were recorded, and for the step methods the excitation (the input per step and the
peak rate or acceleration of the movements)."""

from __future__ import annotations

import math

import numpy as np

from analysis.io import AnalysisInputError, Segment
from analysis.results import StepCalibrationResult
from analysis.selection import select_segments
from rig.run_dir import RunDir
from rig.run_segments import segment_temperature


def result_temperature(run: RunDir, label: str, segments: list[Segment]) -> tuple[float, float] | None:
    """(mean, std or 0) of the reference thermometer over the segments ``label`` (the pattern the result
    was made of) selects; None where the journal names none or holds no reading there. ``segments``: the
    run's (read once per run)."""
    if not label:
        return None
    segs = select_segments(segments, label)
    if not segs:
        return None
    try:
        mean, std = segment_temperature(run, label, min(s.start for s in segs), max(s.end for s in segs))
    except AnalysisInputError:
        return None
    return mean, std or 0.0


def step_excitation(r: StepCalibrationResult) -> str:
    """The input per step and the peak of the movements, in the input's unit."""
    peaks = [abs(s.peak) / r.scale_factor for s in r.steps if s.accepted and r.scale_factor]
    what, unit = ("rate", "rad/s") if r.method == "tilt" else ("velocity", "m/s")
    size = f"{r.input_value:.4g} {r.input_unit} per step"
    return size if not peaks else f"{size}, peak {what} {float(np.median(peaks)):.2g} {unit}"


def describe(temps: list[tuple[float, float]], excitation: str | None) -> str:
    """One line: the temperature (mean, or range over the parts) and the excitation."""
    out = []
    if temps:
        lo, hi = min(t for t, _ in temps), max(t for t, _ in temps)
        spread = max(s for _, s in temps)
        t = f"{lo:.1f} °C" if math.isclose(lo, hi, abs_tol=0.05) else f"{lo:.1f} to {hi:.1f} °C"
        out.append(f"{t} at the sensor" + (f" (± {spread:.1f} K)" if spread >= 0.05 else ""))
    if excitation:
        out.append(excitation)
    return "; ".join(out)
