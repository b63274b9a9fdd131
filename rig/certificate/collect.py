"""The results a certificate is made of, gathered from the runs' result files by kind: the table
methods' steps (with the position each was recorded in), the quiet streams, the multi-position fits,
the noise analyses, and the conditions each was measured under."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import BaseModel

from analysis.earth_multiposition import EarthMultipositionResult
from analysis.gravity_multiposition import GravityMultipositionResult
from analysis.io import Segment
from analysis.results import EarthRotationResult, GravityResult, StepCalibrationResult
from rig.certificate.collected import Collected
from rig.certificate.conditions import result_temperature, step_excitation
from rig.certificate.methods import CALIBRATION_METHODS, MULTIPOSITION, NOISE_MODELS
from rig.certificate.model import MethodResult
from rig.certificate.pooled import method_result
from rig.certificate.runs import certified_analyses, position_label, source
from rig.methods.registry import AMBIENT_PATTERNS
from rig.run_dir import RunDir
from rig.run_input import validated
from rig.run_segments import load_segments


class _ChannelResults(BaseModel):
    results: dict[str, dict[str, Any]]
    recordings: dict[str, dict[str, dict[str, Any]]] | None = None  # label → channel → result, analysed apart
    selection: str | None = None  # the recording's label


def collect(runs: list[RunDir]) -> Collected:
    """Every certified result of ``runs`` (in the runs' order), read once."""
    c = Collected()
    for run in runs:
        segments: list[Segment] | None = None
        for found in certified_analyses(run):
            method, path = found.method, found.file
            if method not in (*CALIBRATION_METHODS, *NOISE_MODELS):
                continue
            data = run.result(path)
            src = source(run, path)
            if method in CALIBRATION_METHODS:
                segments = segments if segments is not None else load_segments(run)
                if (temp := result_temperature(run, found.segments, segments)) is not None:
                    c.temps[src] = temp
            if method in ("tilt", "step"):
                r = validated(StepCalibrationResult, data, path)
                c.steps[f"{r.method}:{r.channel}"].append((src, position_label(run, found), r))
                c.excitation[src] = step_excitation(r)
            elif method == "earth-rotation":
                c.earth.append((src, validated(EarthRotationResult, data, path)))
            elif method == "gravity":
                g = validated(GravityResult, data, path)
                c.gravity[g.channel].append((src, g))
            elif method in MULTIPOSITION:
                c.multi.update(_multiposition(method, data, path, src))
            else:  # the latest run's analysis of each kind, each channel as its model wrote it
                parsed = validated(_ChannelResults, data, path)
                label, channels = _one_recording(parsed)
                model = NOISE_MODELS[method]
                where = f"recordings.{label}." if label else "results."
                part = (src, {ch: validated(model, v, path, f"{where}{ch}.").model_dump(mode="json")
                              for ch, v in channels.items()})
                if method == "allan":
                    c.allans.append((parsed.selection or "", *part))
                    # the self-noise recording's, where there is one: a quiet earth stream is for B only
                    if not (parsed.selection or "").startswith("noise/") and any(
                            sel.startswith("noise/") for sel, _, _ in c.allans[:-1]):
                        continue
                c.noise[method] = part
    return c


def _multiposition(method: str, data: Any, path: Path, src: str) -> dict[str, MethodResult]:
    """Each channel's scale factor of a multi-position result, as a method of the results table."""
    if method == "earth-multiposition":
        e = validated(EarthMultipositionResult, data, path)
        fits = {ch: (g.uncertainty, g.n_positions) for ch, g in e.gyros.items()}
    else:
        gm = validated(GravityMultipositionResult, data, path)
        fits = {ch: (a.uncertainty, a.n_positions) for ch, a in gm.accelerometers.items()}
    note = "beyond the reference method: the bias separated by recording several orientations (see below)"
    return {ch: method_result(MULTIPOSITION[method], ch, budget, n, None, [], [f"{n} orientations; {note}"], [src])
            for ch, (budget, n) in fits.items()}


def _one_recording(data: _ChannelResults) -> tuple[str | None, dict[str, dict[str, Any]]]:
    """A noise result's channels: of its one recording, or, where the step analysed several apart (no
    segments named, several temperatures), of the first, the ambient one where there is one."""
    if data.results or not data.recordings:
        return None, data.results
    recs = data.recordings
    label = next((p for p in AMBIENT_PATTERNS if p in recs), next(iter(recs)))
    return label, recs[label]
