"""Compose a :class:`Certificate` from the results of one or more runs of one sensor.

Everything comes from the run directories: the journal (which analysis wrote which result, the
multimeter readings, start and end), ``results/*.json``, the run's own ``rig.yaml`` (the calibration
context of record), ``sensors.yaml``, ``procedure.yaml`` and the SDS archive (hashed). Results that
belong together are combined as the paper does (section 2.1/2.2): both tilt positions of an axis are
one set of 2n steps (mean and s/√n over all of them), the same for both step-table positions and for
several quiet streams; the Type B lines, common to all positions, are not averaged down.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import math
import subprocess
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel

from analysis.calibration_earth import INDICATIVE
from analysis.earth_multiposition import EarthMultipositionResult
from analysis.gravity_multiposition import GravityMultipositionResult
from analysis.io import AnalysisInputError, Segment
from analysis.ord import OperatingRange
from analysis.results import EarthRotationResult, GravityResult, SectionScaleFactor, StepCalibrationResult
from analysis.section_stats import section_type_a
from analysis.self_noise import AllanAnalysis, PsdAnalysis
from analysis.temperature_dependence import TemperatureDependence
from analysis.uncertainty import (
    STATEMENT_K2,
    UncertaintyBudget,
    UncertaintyComponent,
    combine,
    component,
    type_a,
)
from analysis.uncertainty import type_a_component as _type_a_line
from rig.calibration_context import CalibrationContext
from rig.certificate.beyond import collect_beyond
from rig.certificate.channels import channel_metadata, imu_sample_rate
from rig.certificate.conditions import describe, result_temperature, step_excitation
from rig.certificate.limits import Limits, verdict
from rig.certificate.model import (
    AxisResult,
    Certificate,
    ConformityItem,
    Curve,
    DataFile,
    Dates,
    Environment,
    Item,
    Laboratory,
    MethodResult,
    NoiseSection,
    NoiseValue,
    OrdCurve,
    PositionValue,
    PreviousCalibration,
    ProcedureRun,
    ReferenceItem,
    TemperatureCurve,
)
from rig.certificate.noise_figures import noise_conformity, noise_value
from rig.certificate.noise_scale import in_certified_scale
from rig.certificate.sweep import sweep_tempcos
from rig.config import CHANNELS, GYRO_CHANNELS, load_sensors
from rig.engine.events import ActionStart, Analysis, JournalEvent, Reading, RunStart
from rig.engine.journal import read_journal
from rig.engine.recorder import station_code
from rig.engine.run_state import run_state
from rig.history import History, HistoryEntry, drift_values
from rig.methods.registry import AMBIENT_PATTERNS, contributing, orientation_names
from rig.procedure.plan import Plan
from rig.result_text import value_text
from rig.run_files import load_run_plan
from rig.run_input import RunMeta, data_files, inside, load_meta, load_run_json, non_finite, validated
from rig.run_segments import instruments_of_kind, is_run_dir, load_segments
from rig.text_file import open_regular
from rig.yaml_source import DiagnosticError, load_yaml

GYRO_UNIT = "counts/(rad/s)"
ACC_UNIT = "counts/(m/s²)"


class CertificateInputError(AnalysisInputError):
    """A run directory cannot be certified (names the directory)."""


@dataclass
class _Run:
    path: Path
    meta: RunMeta
    events: list[JournalEvent]
    plan: Plan

    @property
    def run_id(self) -> str:
        return self.meta.run_id

    def analyses(self) -> list[tuple[str, Path]]:
        """(method, result file) of every analysis the engine wrote, in order.

        A result file must be a regular file inside the run's ``results/``: a journal that names
        ``../other_run/results/...`` would otherwise certify another run's result as this one's.
        """
        out = []
        for ev in self.events:
            if not isinstance(ev, Analysis):
                continue
            res = ev.result or {}
            if ev.status == "ok" and res.get("file"):
                if str(res.get("segments") or "").startswith("temperature/"):
                    continue  # the sweep's scale factor against temperature, not the basement calibration
                out.append((ev.method, inside(self.path, str(res["file"]), folder="results",
                                              role=f"result of the {ev.method} analysis named in the journal")))
        return out


@dataclass
class _Collected:
    steps: dict[str, list[tuple[str, StepCalibrationResult]]] = field(default_factory=lambda: defaultdict(list))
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


def load_run(path: Path) -> _Run:
    """Read what a certificate needs from a run directory (as untrusted input: :mod:`rig.run_input`)."""
    if not is_run_dir(path) or not (path / "run.json").is_file():
        raise CertificateInputError(f"{path}: not a run directory (no journal.jsonl / run.json)")
    meta = load_meta(path)
    plan = load_run_plan(path)
    return _Run(path=path, meta=meta, events=list(read_journal(inside(path, "journal.jsonl"))), plan=plan)


@dataclass(frozen=True)
class _Completeness:
    status: str  # as the certificate shows it
    missing: str | None = None  # why the run is not complete (None: it is)
    own: bool = False  # the run's own certificate step asks (--provisional is no answer there)


def _completeness(run: _Run, own_run: Path | None) -> _Completeness:
    """Whether ``run`` is over (:func:`~rig.engine.run_state.run_state`).

    ``own_run`` is the run whose own ``analyze: {method: certificate}`` step makes this certificate:
    it is running (its engine holds the lock) and has no run_end yet, and that is complete enough
    when the certificate is its last step, so that nothing it measures comes after the certificate.
    """
    state = run_state(run.path)
    if state.state == "ended":
        return _Completeness(state.status or "ended")
    if state.state == "running" and own_run is not None and run.path.resolve() == own_run.resolve():
        last = run.plan.last_index
        now = max((e.index for e in run.events if isinstance(e, ActionStart)), default=0)
        if now == last:
            return _Completeness("running its last step (this certificate)")
        return _Completeness("running", f"a run's own certificate step must be its last; this is step {now}, "
                                        f"and the run goes on to step {last}", own=True)
    return _Completeness(state.state, state.why_not_complete())


def _refuse_incomplete(runs: list[_Run], own_run: Path | None, provisional: bool) -> tuple[dict[str, str], str | None]:
    """Each run's status as shown, and the provisional mark (None: every run is complete).

    A run that is still running or was interrupted is refused (naming it) unless ``provisional``:
    a certificate of part of a run would otherwise look like the calibration of record.
    """
    done = {r.run_id: _completeness(r, own_run) for r in runs}
    missing = [r for r in runs if done[r.run_id].missing is not None]
    if missing and not provisional:
        r, why = missing[0], done[missing[0].run_id]
        raise CertificateInputError(f"{r.path}: not certified: {why.missing}" + ("" if why.own else (
            "; certify it when it has ended, or give --provisional for a certificate marked PROVISIONAL on every page")))
    mark = None
    if missing:
        ids = ", ".join(r.run_id for r in missing)
        mark = f"PROVISIONAL — run{'s' if len(missing) > 1 else ''} {ids} not complete"
    return {k: c.status for k, c in done.items()}, mark


def _rel(run: _Run, p: Path) -> str:
    return f"{run.run_id}/{p.relative_to(run.path)}"


#: the model of each channel's result of a noise analysis (the engine writes them per channel)
_NOISE_MODELS: dict[str, type[BaseModel]] = {"allan": AllanAnalysis, "psd": PsdAnalysis, "ord": OperatingRange,
                                             "temperature": TemperatureDependence}


def _collect(runs: list[_Run]) -> _Collected:
    c = _Collected()
    for run in runs:
        segments: list[Segment] | None = None
        for method, path in run.analyses():
            if method not in (*CALIBRATION_METHODS, *_NOISE_MODELS):
                continue
            data = load_run_json(run.path, path.relative_to(run.path), folder="results")
            src = _rel(run, path)
            if method in CALIBRATION_METHODS:
                segments = segments if segments is not None else load_segments(run.path)
                if (temp := result_temperature(run, path, segments)) is not None:
                    c.temps[src] = temp
            if method in ("tilt", "step"):
                r = validated(StepCalibrationResult, data, path)
                c.steps[f"{r.method}:{r.channel}"].append((src, r))
                c.excitation[src] = step_excitation(r)
            elif method == "earth-rotation":
                c.earth.append((src, validated(EarthRotationResult, data, path)))
            elif method == "gravity":
                g = validated(GravityResult, data, path)
                c.gravity[g.channel].append((src, g))
            elif method in _MULTIPOSITION:
                c.multi.update(_multiposition(method, data, path, src))
            else:  # the latest run's analysis of each kind, each channel as its model wrote it
                parsed = validated(_ChannelResults, data, path)
                label, channels = _one_recording(parsed)
                model = _NOISE_MODELS[method]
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


class _ChannelResults(BaseModel):
    results: dict[str, dict[str, Any]]
    recordings: dict[str, dict[str, dict[str, Any]]] | None = None  # label → channel → result, analysed apart
    selection: str | None = None  # the recording's label


#: the methods whose results a certificate is made of (besides the noise analyses)
CALIBRATION_METHODS = contributing("scale_factor")

#: the methods that give scale factors from several orientations, and the name the results table gives them
_MULTIPOSITION = orientation_names()


def _multiposition(method: str, data: Any, path: Path, src: str) -> dict[str, MethodResult]:
    """Each channel's scale factor of a multi-position result, as a method of the results table."""
    if method == "earth-multiposition":
        e = validated(EarthMultipositionResult, data, path)
        fits = {ch: (g.uncertainty, g.n_positions) for ch, g in e.gyros.items()}
    else:
        gm = validated(GravityMultipositionResult, data, path)
        fits = {ch: (a.uncertainty, a.n_positions) for ch, a in gm.accelerometers.items()}
    note = "beyond the reference method: the bias separated by recording several orientations (see below)"
    return {ch: _method_result(_MULTIPOSITION[method], ch, budget, n, None, [], [f"{n} orientations; {note}"], [src])
            for ch, (budget, n) in fits.items()}


def _one_recording(data: _ChannelResults) -> tuple[str | None, dict[str, dict[str, Any]]]:
    """A noise result's channels: of its one recording, or, where the step analysed several apart (no
    segments named, several temperatures), of the first, the ambient one where there is one."""
    if data.results or not data.recordings:
        return None, data.results
    recs = data.recordings
    label = next((p for p in AMBIENT_PATTERNS if p in recs), next(iter(recs)))
    return label, recs[label]


# ------------------------------------------------------------------------------------------- combining
def _pooled_budget(measurand: str, mean: float, unit: str, type_a_line: UncertaintyComponent | None,
                   budgets: list[tuple[float, UncertaintyBudget]]) -> UncertaintyBudget:
    """Type A from all pooled observations; each Type B line once, from the part where it weighs most
    (geometry and references are common to the parts, so they are not averaged down), rescaled to the
    pooled mean when it is a relative effect."""
    lines: list[UncertaintyComponent] = [type_a_line] if type_a_line is not None else []
    best: dict[str, tuple[float, UncertaintyComponent, float]] = {}
    for sf, b in budgets:
        for comp in b.components:
            if comp.type == "A":
                continue
            if comp.name not in best or comp.relative > best[comp.name][0]:
                best[comp.name] = (comp.relative, comp, sf)
    for _, comp, sf in best.values():
        scale = 1.0 if comp.unit == unit else mean / sf  # absolute lines (in the result unit) stay as they are
        lines.append(comp.model_copy(update={"sensitivity": comp.sensitivity * scale}))
    return combine(measurand, mean, unit, lines)


def _method_result(method: str, channel: str, budget: UncertaintyBudget, n: int, std: float | None,
                   positions: list[PositionValue], notes: list[str], sources: list[str]) -> MethodResult:
    return MethodResult(method=method, channel=channel, scale_factor=budget.value,
                        expanded_uncertainty=budget.expanded, k=budget.k, unit=budget.unit,
                        result=value_text(budget.value, budget.expanded),
                        n=n, std=std, positions=positions, budget=budget, notes=notes, sources=sources)


def combine_steps(channel: str, parts: list[tuple[str, StepCalibrationResult]]) -> MethodResult:
    """Both positions (all result files) of one axis and method as one set of steps."""
    # in position order whatever order the runs were given in (the pooled sums then do not depend on it)
    parts = sorted(parts, key=lambda p: (_position_label(p[0]), p[0]))
    method = "tilt table" if parts[0][1].method == "tilt" else "step table"
    per = [np.array([s.scale_factor for s in r.steps if s.accepted and s.scale_factor is not None]) for _, r in parts]
    values = np.concatenate(per)
    if values.size == 0:
        raise CertificateInputError(f"{channel}: no accepted steps in {', '.join(s for s, _ in parts)}")
    _refuse_same_data(channel, [s for s, _ in parts], per, "step")
    mean = float(values.mean())
    unit = parts[0][1].unit
    st = type_a(values)
    line = _type_a_line("repeatability of the steps, all positions (Type A)", st, unit) if st.u is not None else None
    budget = _pooled_budget(f"scale factor {channel} ({method}, {len(parts)} position(s), {values.size} steps)",
                            mean, unit, line, [(r.scale_factor, r.uncertainty) for _, r in parts])
    positions = [PositionValue(label=_position_label(src), scale_factor=r.scale_factor, n=r.n_steps, std=r.std)
                 for src, r in parts]
    notes = []
    if len(parts) == 2:
        d = parts[0][1].scale_factor - parts[1][1].scale_factor
        notes.append(f"difference between the positions {d:+.0f} {unit} "
                     f"({d / mean:+.2%}); both positions are pooled as in the paper (the tilt leaking into the "
                     "other axes changes sign with the turn; the alignment's cosine error does not, and is in "
                     "the budget)")
    std = float(values.std(ddof=1)) if values.size > 1 else None
    return _method_result(method, channel, budget, int(values.size), std, positions, notes, [s for s, _ in parts])


def _refuse_same_data(channel: str, sources: list[str], per: list[np.ndarray], what: str) -> None:
    """Two recordings never give the same per-step (or per-section) values to the last bit: results
    that do are one recording analysed twice or a copied run, and pooling them would shrink the Type A
    line by √2 with no new data."""
    for i in range(len(per)):
        for j in range(i + 1, len(per)):
            if per[i].size and np.array_equal(per[i], per[j]):
                raise CertificateInputError(
                    f"{channel}: {sources[i]} and {sources[j]} hold the same {per[i].size} {what} values to the "
                    "last digit: one recording analysed twice or a copied run (a simulated rig draws the same "
                    "noise for the same --seed); pooling them would shrink U with no new data: certify one of "
                    "them, or record the other again")


def _position_label(src: str) -> str:
    name = src.rsplit("/", 1)[-1].removesuffix(".json")
    return name.rsplit("_", 1)[-1] if "_pos" in name else name


def combine_sections(method: str, channel: str, parts: list[tuple[str, SectionScaleFactor]], unit: str) -> MethodResult:
    """Several quiet streams (earth rotation or gravity) as one set of sections: the Type A of batch
    means over the streams, each Type B line (the bias limits among them) once. Indicative if any
    stream is (a bias neither separated nor bounded)."""
    per = [np.asarray(p.values) for _, p in parts]
    _refuse_same_data(channel, [s for s, _ in parts], per, "section")
    values = np.concatenate(per)
    mean = float(values.mean())
    positions = [PositionValue(label=src.rsplit("/", 1)[-1].removesuffix(".json"), scale_factor=p.scale_factor,
                               n=p.n_sections, std=p.std) for src, p in parts]
    std = float(values.std(ddof=1)) if values.size > 1 else None
    sources = [s for s, _ in parts]
    indicative = next((p.indicative or INDICATIVE for _, p in parts if p.uncertainty is None), None)
    if indicative is not None:
        return MethodResult(method=method, channel=channel, scale_factor=mean, expanded_uncertainty=None, k=None,
                            unit=unit, result=f"{mean:.0f} ({indicative})", n=int(values.size), std=std,
                            positions=positions, budget=None, indicative=indicative,
                            notes=["the sensor bias is neither separated nor bounded: no uncertainty, no verdict"],
                            sources=sources)
    ta = section_type_a([p.values for _, p in parts])
    st = ta.stats
    line = component("scatter of the sections, all streams (Type A, batch means)", st.mean, unit, st.u or 0.0,
                     "normal", 1.0, divisor=1.0, dof=float(st.dof), type="A", note=ta.note) if st.u is not None else None
    budget = _pooled_budget(f"scale factor {channel} ({method}, {values.size} sections)", mean, unit, line,
                            [(p.scale_factor, p.uncertainty) for _, p in parts if p.uncertainty is not None])
    return _method_result(method, channel, budget, int(values.size), std, positions,
                          ["the sensor bias is not separated from the earth signal in one orientation: its limits "
                           "are in the budget"], sources)


def _gravity_as_sections(g: GravityResult) -> SectionScaleFactor:
    return SectionScaleFactor(scale_factor=g.scale_factor, std=g.std, n_sections=g.n_sections, reference=g.g,
                              reference_unit="m/s²", values=g.values, uncertainty=g.uncertainty,
                              indicative=g.indicative)


def _axis(channel: str, primary: MethodResult, secondary: MethodResult | None) -> AxisResult:
    gyro = channel in GYRO_CHANNELS
    diff = en = None
    if secondary is not None:
        diff = primary.scale_factor - secondary.scale_factor
        if primary.expanded_uncertainty is not None and secondary.expanded_uncertainty is not None:
            en = diff / math.hypot(primary.expanded_uncertainty, secondary.expanded_uncertainty)
    return AxisResult(channel=channel, quantity="rotation rate" if gyro else "acceleration",
                      input_units="rad/s" if gyro else "m/s**2", primary=primary, secondary=secondary,
                      difference=diff, difference_en=en)


def _results(c: _Collected) -> tuple[list[AxisResult], list[MethodResult]]:
    by_channel: dict[str, list[MethodResult]] = defaultdict(list)
    other: list[MethodResult] = []
    for key in sorted(c.steps):
        channel = key.split(":", 1)[1]
        by_channel[channel].append(combine_steps(channel, c.steps[key]))
    if c.earth:
        z = c.earth[0][1].channels["z"]
        by_channel[z].append(combine_sections("earth rotation (vertical)", z,
                                              [(s, e.vertical) for s, e in c.earth], GYRO_UNIT))
        names = c.earth[0][1].channels
        other.append(combine_sections("earth rotation (horizontal, heading unknown)", f"{names['x']}/{names['y']}",
                                      [(s, e.horizontal) for s, e in c.earth], GYRO_UNIT))
        other.append(combine_sections("earth rotation (total, all gyros)", "HJ*",
                                      [(s, e.total) for s, e in c.earth], GYRO_UNIT))
    for channel, parts in sorted(c.gravity.items()):
        by_channel[channel].append(combine_sections("gravity", channel,
                                                    [(s, _gravity_as_sections(g)) for s, g in parts], ACC_UNIT))
    for channel, m in c.multi.items():
        by_channel[channel].append(m)
    quiet = {"earth rotation": "quiet, the earth's rotation", "gravity": "quiet, local gravity",
             "multi-position": "quiet, several orientations on the pier"}

    def conditioned(m: MethodResult) -> MethodResult:
        excitation = next((c.excitation[s] for s in m.sources if s in c.excitation),
                          next((v for k, v in quiet.items() if m.method.startswith(k)), None))
        return m.model_copy(update={"conditions": describe([c.temps[s] for s in m.sources if s in c.temps],
                                                           excitation)})

    by_channel = {ch: [conditioned(m) for m in ms] for ch, ms in by_channel.items()}
    other = [conditioned(m) for m in other]
    axes = []
    for channel in CHANNELS:
        methods = by_channel.get(channel)
        if methods:
            # the table methods first: they are the primary calibration, the paper's earth signal the
            # check, then the multi-position fits (where a table calibrates no axis, HNY, they are its
            # calibration); an indicative result, without an uncertainty, never before one with
            methods.sort(key=lambda m: (m.budget is None, 0 if m.method.endswith("table")
                                        else 2 if m.method in _MULTIPOSITION.values() else 1))
            axes.append(_axis(channel, methods[0], methods[1] if len(methods) > 1 else None))
    return axes, other


# ------------------------------------------------------------------------------------------- noise
def _log_decimate(x: list[float], y: list[float], n: int = 400) -> tuple[list[float], list[float]]:
    xa, ya = np.asarray(x), np.asarray(y)
    keep = xa > 0
    xa, ya = xa[keep], ya[keep]
    if xa.size <= n:
        return [float(v) for v in xa], [float(v) for v in ya]
    idx = np.unique(np.geomspace(1, xa.size, n).astype(int) - 1)
    return [float(v) for v in xa[idx]], [float(v) for v in ya[idx]]


def _short_tau(sections: list[dict[str, Any]]) -> dict[str, Any]:
    """The dominant noise type at the shortest τ (the first Allan section), named as Table 1 of the paper
    does: a slope of −1/2 is white noise of the rate (angle random walk) or acceleration (velocity r. w.)."""
    if not sections:
        return {}
    s = sections[0]
    name = str(s["noise_type"])
    if s.get("rounded_slope") == -0.5:
        name = f"white noise ({name})"
    return {"short_tau_noise": name, "short_tau_range": (float(s["tau_min"]), float(s["tau_max"]))}


def _allan(src: str, res: dict[str, Any], out: NoiseSection) -> None:
    for ch in CHANNELS:
        if ch not in res:
            continue
        a, nt = res[ch]["allan"], res[ch]["noise"]
        v = noise_value(ch, nt).model_copy(update={"n_samples": int(a["n_samples"]), "segments": src,
                                                 **_short_tau(nt.get("sections") or [])})
        out.values.append(v)
        out.allan.append(Curve(channel=ch, x=a["taus"], y=a["adev"], y2=a["mdev"], lo=a["adev_lo"],
                               hi=a["adev_hi"], unit=a["unit"]))


def _psd(src: str, res: dict[str, Any], out: NoiseSection) -> None:
    for ch in CHANNELS:
        if ch in res:
            p = res[ch]["psd"]
            f, s = _log_decimate(p["frequency"], p["psd"])
            out.psd.append(Curve(channel=ch, x=f, y=[math.sqrt(max(v, 0.0)) for v in s], unit=p["unit"]))


def _temperature(src: str, res: dict[str, Any], out: NoiseSection) -> None:
    for ch in CHANNELS:
        if ch not in res:
            continue
        t = res[ch]
        for fit in t["fits"]:
            j = int(np.argmin(np.abs(np.asarray(t["band_centres"]) - fit["band_centre"])))
            out.temperature.append(TemperatureCurve(
                channel=ch, temperatures=t["temperatures"], band_centre=fit["band_centre"],
                median=[row[j] for row in t["median"]], slope=fit["slope"], unit=t["unit"]))


def _ord(src: str, res: dict[str, Any], out: NoiseSection) -> None:
    for ch in CHANNELS:
        if ch in res:
            o = res[ch]
            out.ord.append(OrdCurve(channel=ch, band_centres=o["band_centres"], noise_rms=o["noise_rms"],
                                    clip_rms=o["clip_rms"], unit=o["unit"], convention=o["convention"]))


#: the certificate's noise section, part by part, in the order it shows them
_NOISE_PARTS = {"allan": _allan, "psd": _psd, "temperature": _temperature, "ord": _ord}


def _noise(c: _Collected) -> NoiseSection:
    out = NoiseSection()
    for kind, part in _NOISE_PARTS.items():
        if kind in c.noise:
            src, res = c.noise[kind]
            try:
                part(src, res, out)
            except (ValueError, IndexError) as exc:  # arrays of the model's types that do not fit together
                raise CertificateInputError(f"{src}: the {kind} result cannot be used: "
                                            f"{str(exc).splitlines()[0]}") from None
    out.values = [_longest_b(v, c.allans) for v in out.values]
    return out


def _longest_b(v: NoiseValue, allans: list[tuple[str, str, dict[str, Any]]]) -> NoiseValue:
    """The bias instability from the longest quiet recording of the channel (the earth streams: a
    self-noise hour ends at τ where the Allan deviation still falls as τ^-1/2)."""
    best = max(((src, res[v.channel]) for _, src, res in allans if v.channel in res),
               key=lambda p: int(p[1]["allan"]["n_samples"]), default=None)
    if best is None or int(best[1]["allan"]["n_samples"]) <= v.n_samples:
        return v
    src, res = best
    b = noise_value(v.channel, res["noise"])
    return v.model_copy(update={"bias_instability": b.bias_instability, "bias_instability_source": src,
                                "bias_instability_samples": int(res["allan"]["n_samples"])})


# ------------------------------------------------------------------------------------------- the rest
def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open_regular(path) as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _data_files(runs: list[_Run]) -> list[DataFile]:
    """The hash of every file of each run's ``data/`` tree: only regular files inside it (a symlink
    that leads out, or a FIFO or device, is refused: the certificate vouches for the run's own data)."""
    out = []
    for run in runs:
        # the archive's files: not the recorder's tail file (nor anything named with a leading '.'),
        # which a running run's own certificate step would otherwise hash as it changes
        for p in (f for f in data_files(run.path) if not f.name.startswith(".")):
            out.append(DataFile(path=_rel(run, p), sha256=sha256_file(p), bytes=p.stat().st_size))
    return out


def _defaults(procedure_file: str, base: Path, key: str = "default") -> dict[str, str]:
    """The procedure file's parameter defaults (or, ``key="reference"``, the reference method's values)
    as text; none when the file is gone or is no procedure (it is read within the procedure files'
    limits)."""
    if not procedure_file:
        return {}
    for cand in (Path(procedure_file), base / procedure_file):
        if cand.is_file():
            try:
                doc = load_yaml(cand).data
            except DiagnosticError:
                return {}
            params = doc.get("parameters") if isinstance(doc, dict) else None
            if not isinstance(params, dict):
                return {}
            return {k: _as_text(v[key]) for k, v in params.items()
                    if isinstance(v, dict) and v.get(key) is not None}
    return {}


#: parameters that say who and when, not how: never a deviation from the method
_ADMINISTRATIVE = ("customer", "received")


def _run_parameter(runs: list[_Run], name: str, pick: Callable[[list[str]], str]) -> str | None:
    """A parameter the runs' procedures declare (``customer``, ``received``), where given: ``pick`` of the
    runs' values (the earliest receipt date)."""
    values = [str(v).strip() for r in runs if (v := r.plan.parameters.get(name)) is not None and str(v).strip()]
    return pick(values) if values else None


def _as_text(value: object) -> str:
    """A parameter value as the plan records it: lists comma-separated (the --set form)."""
    if isinstance(value, list | tuple):
        return ",".join(str(v) for v in value)
    return str(value)


def _same(a: str, b: str) -> bool:
    # '20 degC,25 degC' and '20 degC, 25 degC' are the same value, and so are 0 and 0.0
    x, y = "".join(a.split()), "".join(b.split())
    if x == y:
        return True
    try:
        return float(x) == float(y)
    except ValueError:
        return False


def _procedure(run: _Run, repo: Path, status: str) -> ProcedureRun:
    params = {k: _as_text(v) for k, v in run.plan.parameters.items()}
    defaults = _defaults(run.meta.procedure_file, repo)
    dev = [f"{k} = {v} (default {defaults[k]})" for k, v in params.items()
           if k in defaults and not _same(defaults[k], v) and k not in _ADMINISTRATIVE]
    reference = _defaults(run.meta.procedure_file, repo, key="reference")
    dev += [f"{k} = {v} (reference method: {reference[k]})" for k, v in params.items()
            if k in reference and not _same(reference[k], v)]
    return ProcedureRun(run_id=run.run_id, procedure=run.plan.procedure, title=run.plan.title,
                        revision=run.plan.revision, status=status, parameters=params, deviations=dev,
                        sha256=sha256_file(run.path / "procedure.yaml"))


def _environment(runs: list[_Run]) -> Environment:
    # the reference thermometers by kind: each run's own rig file names them
    names = {r.path: instruments_of_kind(r.path, "thermometer") for r in runs}
    shown = ", ".join(dict.fromkeys(n for ns in names.values() for n in ns)) or "reference thermometer"
    # a thermometer's NaN is journalled as read; it is no temperature of the calibration
    vals = [e.value for r in runs for e in r.events
            if isinstance(e, Reading) and e.instrument in names[r.path] and e.value is not None
            and math.isfinite(e.value)]
    if not vals:
        return Environment(source=f"{shown} (no readings in these runs)", n_readings=0, mean=None, minimum=None,
                           maximum=None)
    return Environment(source=f"{shown} probe at the sensor", n_readings=len(vals), mean=float(np.mean(vals)),
                       minimum=float(min(vals)), maximum=float(max(vals)))


def _times(runs: list[_Run]) -> tuple[str, str]:
    starts = [e.utc for r in runs for e in r.events if isinstance(e, RunStart)]
    ends = [e.utc for r in runs for e in r.events]
    return min(starts or ends), max(ends)


def _conformity(axes: list[AxisResult], noise: NoiseSection, limits: Limits) -> list[ConformityItem]:
    out = []
    for a in axes:
        lim = limits.scale_factor(a.channel)
        if lim is None:
            continue
        if a.primary.expanded_uncertainty is None:  # indicative: no verdict
            continue
        lo, hi = lim.nominal * (1 - lim.tolerance), lim.nominal * (1 + lim.tolerance)
        w = limits.guard_band_k * a.primary.expanded_uncertainty
        out.append(ConformityItem(channel=a.channel, quantity=f"scale factor ({a.primary.method})",
                                  value=a.primary.scale_factor, expanded_uncertainty=a.primary.expanded_uncertainty,
                                  unit=a.primary.unit, lower=lo, upper=hi, guard_band=w,
                                  verdict=verdict(a.primary.scale_factor, lo, hi, w)))
    for v in noise.values:
        out += noise_conformity(v, limits)
    return out


def _software(repo: Path) -> dict[str, str]:
    try:
        version = importlib.metadata.version("sixcal")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - run from a source tree
        version = "unknown"
    out = {"name": "sixcal", "version": version}
    try:
        rev = subprocess.run(["git", "-C", str(repo), "rev-parse", "--short=12", "HEAD"], capture_output=True,
                             text=True, timeout=5, check=False)
        if rev.returncode == 0:
            out["git"] = rev.stdout.strip()
    except OSError:
        pass
    return out


class Issue(BaseModel):
    """What differs between two issues of the same content: the number and the date."""

    number: str
    issued: str


def issue_date(now: datetime, cert: Certificate) -> str:
    """The date of issue: never before the end of calibration. A simulated rig's runs have the run's
    own clock, whose days lie ahead of the wall clock's (31 simulated hours in a minute): its
    certificate is dated the day the calibration ended on that clock."""
    end = cert.dates.calibration_end[:10]
    if cert.laboratory.simulated:
        return end
    return max(now.date().isoformat(), end)


def compose(run_dirs: list[Path], *, limits: Limits, limits_path: Path, history: History | None,
            issue: Issue, serial: str | None = None, own_run: Path | None = None,
            provisional: bool = False, lab_path: Path | None = None) -> Certificate:
    """The certificate of one sensor from ``run_dirs`` (all of that sensor).

    A run that is still running or was interrupted is refused, unless ``provisional`` (the
    certificate is then marked so); ``own_run``: the run whose last step makes this certificate.
    """
    from rig.certificate.laboratory import DEFAULT_LAB, load_lab
    from rig.config import REPO_ROOT

    lab = load_lab(lab_path or DEFAULT_LAB)
    runs = [load_run(Path(p)) for p in run_dirs]
    serials = sorted({r.meta.sensor for r in runs})
    if serial is not None:
        runs = [r for r in runs if r.meta.sensor == serial]
        if not runs:
            raise CertificateInputError(f"no run of sensor {serial} among {', '.join(map(str, run_dirs))}")
    elif len(serials) > 1:
        raise CertificateInputError(f"the runs are of several sensors ({', '.join(serials)}): give --sensor")
    serial = runs[0].meta.sensor
    runs.sort(key=lambda r: next((e.ts for e in r.events if isinstance(e, RunStart)), 0.0))
    statuses, mark = _refuse_incomplete(runs, own_run, provisional)
    ctx = CalibrationContext.of_run(runs[0].path)
    inventory = load_sensors(inside(runs[0].path, "sensors.yaml"))
    spec = inventory.get(serial)
    collected = _collected_or_fail(runs)
    axes, other = _results(collected)
    noise = in_certified_scale(_noise(collected), {
        a.channel: inventory.scale_factor(spec, a.channel) / a.primary.scale_factor
        for a in axes if a.primary.expanded_uncertainty is not None and spec.is_connected(a.channel)})
    start, end = _times(runs)
    connected = [c for c in CHANNELS if spec.is_connected(c)]
    previous: list[PreviousCalibration] = []
    if history is not None:
        for a in axes:
            prev = history.previous(serial, a.channel, start)
            if prev is not None:
                d = drift_values(a.primary.scale_factor, a.primary.expanded_uncertainty, end, prev)
                previous.append(PreviousCalibration(channel=a.channel, method=prev.method, certificate=prev.certificate,
                                                    calibration_end=prev.calibration_end, scale_factor=prev.scale_factor,
                                                    expanded_uncertainty=prev.expanded_uncertainty, **d))
    refs = [ReferenceItem(name=r.name, description=r.description, serial=r.serial, certificate=r.certificate,
                          calibrated=r.calibrated.isoformat() if r.calibrated else None,
                          calibration_due=r.calibration_due.isoformat(), uncertainty=r.uncertainty,
                          valid_at_calibration=r.calibration_due.isoformat() >= end[:10]) for r in ctx.references]
    statements = [
        "The results relate only to the item calibrated.",
        "This certificate shall not be reproduced except in full without the written approval of the laboratory.",
        "No recommendation on the calibration interval is made (ISO/IEC 17025:2017 §7.8.4.3).",
    ]
    if ctx.simulated:
        statements.insert(0, "Made on the SIMULATED rig: the values describe the simulator, not a physical item.")
    if mark is not None:
        statements.insert(0, f"{mark}: issued before the run ended (see the status under methods and procedures); "
                             "its results may change, and it is not entered in the calibration history.")
    traceability = (
        "The tilt-table input angle is traceable to the SI metre through the table gauge and the bridge length, "
        "the time base through the observatory GNSS clock, and the temperatures through the calibrated "
        "thermometer, each with the certificate listed under reference equipment. Earth-rotation results use "
        f"the IERS nominal rate 7.292115e-5 rad/s and the site latitude {ctx.latitude_deg:g}°; gravity results "
        f"use g = {ctx.gravity:.5f} m/s² ({ctx.gravity_source or 'source not stated'}).")
    cert = Certificate(
        number=issue.number,
        laboratory=Laboratory(name=ctx.rig_name, organisation=lab.name, address=lab.address,
                              accreditation=lab.accreditation, site=ctx.site_name, latitude_deg=ctx.latitude_deg,
                              longitude_deg=ctx.longitude_deg, height_m=ctx.height_m, simulated=ctx.simulated),
        item=Item(manufacturer=inventory.manufacturer, model=inventory.model, serial=serial,
                  station=f"{ctx.network}.{station_code(serial)}.{ctx.location}", channels=connected,
                  not_connected=[c for c in CHANNELS if c not in connected],
                  condition="as received; no adjustment made by the laboratory",
                  customer=_run_parameter(runs, "customer", min), received=_run_parameter(runs, "received", min)),
        dates=Dates(calibration_start=start, calibration_end=end, issued=issue.issued),
        procedures=[_procedure(r, REPO_ROOT, statuses[r.run_id]) for r in runs], provisional=mark,
        references=refs, environment=_environment(runs), results=axes, other_results=other,
        tempcos=sweep_tempcos(runs),
        not_calibrated=[c for c in connected if c not in {a.channel for a in axes}],
        noise=noise, limits_file=_shown(limits_path, REPO_ROOT), limits_sha256=sha256_file(limits_path),
        decision_rule=limits.decision_rule, conformity=_conformity(axes, noise, limits), previous=previous,
        traceability=traceability, uncertainty_statement=STATEMENT_K2, statements=statements,
        software=_software(REPO_ROOT), data_files=_data_files(runs), beyond=collect_beyond(runs),
        channel_metadata=channel_metadata([(r.run_id, r.events) for r in runs], connected=connected, axes=axes,
                                          inventory=inventory, spec=spec, ctx=ctx,
                                          sample_rate=imu_sample_rate([r.path / "rig.yaml" for r in runs])),
    )
    # the results' files hold finite numbers only (rig.run_input), but arithmetic on them can still
    # overflow: refused here, before a number is drawn or a file written (a NaN scale factor made
    # the PDF, then failed the history's NOT NULL)
    where = non_finite(cert.model_dump())
    if where is not None:
        raise CertificateInputError(f"{', '.join(str(r.path) for r in runs)}: not certified: the certificate's "
                                    f"{where} is not a finite number")
    return cert


def _shown(path: Path, repo: Path) -> str:
    """A path as the certificate shows it: relative to the repository when inside it."""
    try:
        return str(path.resolve().relative_to(repo))
    except ValueError:
        return str(path)


def method_results(run_dirs: list[Path]) -> tuple[list[AxisResult], list[MethodResult]]:
    """The certificate's scale-factor results of these runs (per axis, and those of no one axis), pooled
    as the certificate pools them: what ``bench/bench_coverage.py`` checks against the simulator's truth."""
    return _results(_collected_or_fail([load_run(Path(d)) for d in run_dirs]))


def _collected_or_fail(runs: list[_Run]) -> _Collected:
    c = _collect(runs)
    if not c.steps and not c.earth and not c.gravity and not c.multi:
        raise CertificateInputError(
            f"{', '.join(str(r.path) for r in runs)}: no scale-factor result ({', '.join(CALIBRATION_METHODS)}) "
            "in the journal; nothing to certify")
    return c


def history_entries(cert: Certificate) -> list[HistoryEntry]:
    """The certified results of a certificate, as history rows."""
    return [HistoryEntry(certificate=cert.number, serial=cert.item.serial, channel=a.channel, method=a.primary.method,
                         scale_factor=a.primary.scale_factor, expanded_uncertainty=a.primary.expanded_uncertainty,
                         unit=a.primary.unit, calibration_start=cert.dates.calibration_start,
                         calibration_end=cert.dates.calibration_end, issued=cert.dates.issued,
                         runs=[p.run_id for p in cert.procedures]) for a in cert.results]


def today() -> str:
    return datetime.now(UTC).date().isoformat()
