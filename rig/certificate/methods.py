"""The analysis methods a certificate is made of, in one place: which give its scale factors, which of
those fit several orientations (and the name its results table gives them), and the model of each
channel's result of a noise analysis."""

from __future__ import annotations

from pydantic import BaseModel

from analysis.ord import OperatingRange
from analysis.self_noise import AllanAnalysis, PsdAnalysis
from analysis.temperature_dependence import TemperatureDependence

#: the methods whose results a certificate is made of (besides the noise analyses)
CALIBRATION_METHODS = ("tilt", "step", "earth-rotation", "gravity", "earth-multiposition", "gravity-multiposition")

#: the methods that give scale factors from several orientations, and the name the results table gives them
MULTIPOSITION = {"earth-multiposition": "multi-position (earth rate)", "gravity-multiposition": "multi-position (gravity)"}

#: the model of each channel's result of a noise analysis (the engine writes them per channel)
NOISE_MODELS: dict[str, type[BaseModel]] = {"allan": AllanAnalysis, "psd": PsdAnalysis, "ord": OperatingRange,
                                            "temperature": TemperatureDependence}

__all__ = ["CALIBRATION_METHODS", "MULTIPOSITION", "NOISE_MODELS"]
