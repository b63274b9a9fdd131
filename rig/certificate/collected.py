"""What a certificate gathers from its runs' result files, by kind (:func:`rig.certificate.collect.collect`
fills it; the results table and the noise section are made of it)."""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any

from analysis.results import EarthRotationResult, GravityResult, StepCalibrationResult
from rig.certificate.model import MethodResult


@dataclass
class Collected:
    # method:channel -> (source, position label, result) of each position
    steps: dict[str, list[tuple[str, str, StepCalibrationResult]]] = field(default_factory=lambda: defaultdict(list))
    earth: list[tuple[str, EarthRotationResult]] = field(default_factory=list)
    gravity: dict[str, list[tuple[str, GravityResult]]] = field(default_factory=lambda: defaultdict(list))
    noise: dict[str, tuple[str, dict[str, Any]]] = field(default_factory=dict)  # kind -> (source, results)
    # source → the temperature at the sensor while its data were recorded (mean, std)
    temps: dict[str, tuple[float, float]] = field(default_factory=dict)
    excitation: dict[str, str] = field(default_factory=dict)  # source → the step methods' excitation
    # every Allan analysis: (its recording's label, source, channel → result); B from the longest
    allans: list[tuple[str, str, dict[str, Any]]] = field(default_factory=list)
    # channel -> the latest multi-position scale factor (several orientations: the bias separated)
    multi: dict[str, MethodResult] = field(default_factory=dict)

    def has_scale_factors(self) -> bool:
        return bool(self.steps or self.earth or self.gravity or self.multi)
