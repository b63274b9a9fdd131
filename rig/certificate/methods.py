"""The analysis methods a certificate is made of, from the method registry (:mod:`rig.methods`): which
give its scale factors, which of those fit several orientations (and the name its results table gives
them), and the model of each channel's result of a noise analysis."""

from __future__ import annotations

from pydantic import BaseModel

from analysis.ord import OperatingRange
from analysis.self_noise import AllanAnalysis, PsdAnalysis
from analysis.temperature_dependence import TemperatureDependence
from rig.methods.registry import contributing, orientation_names

#: the methods whose results a certificate is made of (besides the noise analyses)
CALIBRATION_METHODS = contributing("scale_factor")

#: the methods that give scale factors from several orientations, and the name the results table gives them
MULTIPOSITION = orientation_names()

#: the model of each channel's result of a noise analysis (the engine writes them per channel)
NOISE_MODELS: dict[str, type[BaseModel]] = {"allan": AllanAnalysis, "psd": PsdAnalysis, "ord": OperatingRange,
                                            "temperature": TemperatureDependence}

__all__ = ["CALIBRATION_METHODS", "MULTIPOSITION", "NOISE_MODELS"]
