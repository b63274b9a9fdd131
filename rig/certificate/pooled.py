"""The certificate's scale-factor results: each method's parts pooled (:mod:`analysis.pooling`) into one
:class:`MethodResult` (both tilt positions of an axis are one set of 2n steps, several quiet streams one
set of sections), and each axis given its primary method and the check beside it."""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

from analysis.calibration_earth import INDICATIVE
from analysis.pooling import identical_parts, pooled_budget, pooled_sample
from analysis.results import GravityResult, SectionScaleFactor, StepCalibrationResult
from analysis.section_stats import section_type_a
from analysis.uncertainty import UncertaintyBudget, component, type_a
from analysis.uncertainty import type_a_component as _type_a_line
from rig.certificate.collected import Collected
from rig.certificate.conditions import describe
from rig.certificate.methods import MULTIPOSITION
from rig.certificate.model import AxisResult, MethodResult, PositionValue
from rig.certificate.runs import CertificateInputError
from rig.config import CHANNELS, GYRO_CHANNELS
from rig.result_text import value_text
from rig.units import ACC_SCALE_UNIT, GYRO_SCALE_UNIT, input_quantity


def method_result(method: str, channel: str, budget: UncertaintyBudget, n: int, std: float | None,
                  positions: list[PositionValue], notes: list[str], sources: list[str]) -> MethodResult:
    return MethodResult(method=method, channel=channel, scale_factor=budget.value,
                        expanded_uncertainty=budget.expanded, k=budget.k, unit=budget.unit,
                        result=value_text(budget.value, budget.expanded),
                        n=n, std=std, positions=positions, budget=budget, notes=notes, sources=sources)


def _refuse_same_data(channel: str, sources: list[str], per: list[np.ndarray], what: str) -> None:
    same = identical_parts(per)
    if same is not None:
        i, j = same
        raise CertificateInputError(
            f"{channel}: {sources[i]} and {sources[j]} hold the same {per[i].size} {what} values to the "
            "last digit: one recording analysed twice or a copied run (a simulated rig draws the same "
            "noise for the same --seed); pooling them would shrink U with no new data: certify one of "
            "them, or record the other again")


def combine_steps(channel: str, parts: list[tuple[str, str, StepCalibrationResult]]) -> MethodResult:
    """Both positions (all result files) of one axis and method as one set of steps; ``parts``: each
    result's source, the position it was recorded in, and the result."""
    # in position order whatever order the runs were given in (the pooled sums then do not depend on it)
    parts = sorted(parts, key=lambda p: (p[1], p[0]))
    method = "tilt table" if parts[0][2].method == "tilt" else "step table"
    per = [np.array([s.scale_factor for s in r.steps if s.accepted and s.scale_factor is not None]) for _, _, r in parts]
    values, mean, std = pooled_sample(per)
    if values.size == 0:
        raise CertificateInputError(f"{channel}: no accepted steps in {', '.join(s for s, _, _ in parts)}")
    _refuse_same_data(channel, [s for s, _, _ in parts], per, "step")
    unit = parts[0][2].unit
    st = type_a(values)
    line = _type_a_line("repeatability of the steps, all positions (Type A)", st, unit) if st.u is not None else None
    budget = pooled_budget(f"scale factor {channel} ({method}, {len(parts)} position(s), {values.size} steps)",
                           mean, unit, line, [(r.scale_factor, r.uncertainty) for _, _, r in parts])
    positions = [PositionValue(label=label, scale_factor=r.scale_factor, n=r.n_steps, std=r.std)
                 for _, label, r in parts]
    notes = []
    if len(parts) == 2:
        d = parts[0][2].scale_factor - parts[1][2].scale_factor
        notes.append(f"difference between the positions {d:+.0f} {unit} "
                     f"({d / mean:+.2%}); both positions are pooled as in the paper (the tilt leaking into the "
                     "other axes changes sign with the turn; the alignment's cosine error does not, and is in "
                     "the budget)")
    return method_result(method, channel, budget, int(values.size), std, positions, notes, [s for s, _, _ in parts])


def combine_sections(method: str, channel: str, parts: list[tuple[str, SectionScaleFactor]], unit: str) -> MethodResult:
    """Several quiet streams (earth rotation or gravity) as one set of sections: the Type A of batch
    means over the streams, each Type B line (the bias limits among them) once. Indicative if any
    stream is (a bias neither separated nor bounded)."""
    per = [np.asarray(p.values) for _, p in parts]
    _refuse_same_data(channel, [s for s, _ in parts], per, "section")
    values, mean, std = pooled_sample(per)
    positions = [PositionValue(label=src.rsplit("/", 1)[-1].removesuffix(".json"), scale_factor=p.scale_factor,
                               n=p.n_sections, std=p.std) for src, p in parts]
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
    budget = pooled_budget(f"scale factor {channel} ({method}, {values.size} sections)", mean, unit, line,
                           [(p.scale_factor, p.uncertainty) for _, p in parts if p.uncertainty is not None])
    return method_result(method, channel, budget, int(values.size), std, positions,
                         ["the sensor bias is not separated from the earth signal in one orientation: its limits "
                          "are in the budget"], sources)


def _gravity_as_sections(g: GravityResult) -> SectionScaleFactor:
    return SectionScaleFactor(scale_factor=g.scale_factor, std=g.std, n_sections=g.n_sections, reference=g.g,
                              reference_unit="m/s²", values=g.values, uncertainty=g.uncertainty,
                              indicative=g.indicative)


def _axis(channel: str, primary: MethodResult, secondary: MethodResult | None) -> AxisResult:
    quantity, input_units = input_quantity(channel in GYRO_CHANNELS)
    diff = en = None
    if secondary is not None:
        diff = primary.scale_factor - secondary.scale_factor
        if primary.expanded_uncertainty is not None and secondary.expanded_uncertainty is not None:
            en = diff / math.hypot(primary.expanded_uncertainty, secondary.expanded_uncertainty)
    return AxisResult(channel=channel, quantity=quantity, input_units=input_units, primary=primary,
                      secondary=secondary, difference=diff, difference_en=en)


def axis_results(c: Collected) -> tuple[list[AxisResult], list[MethodResult]]:
    """Each calibrated axis with its primary method and the check beside it, and the results of no one
    axis (the earth rotation's horizontal and total)."""
    by_channel: dict[str, list[MethodResult]] = defaultdict(list)
    other: list[MethodResult] = []
    for key in sorted(c.steps):
        channel = key.split(":", 1)[1]
        by_channel[channel].append(combine_steps(channel, c.steps[key]))
    if c.earth:
        z = c.earth[0][1].channels["z"]
        by_channel[z].append(combine_sections("earth rotation (vertical)", z,
                                              [(s, e.vertical) for s, e in c.earth], GYRO_SCALE_UNIT))
        names = c.earth[0][1].channels
        other.append(combine_sections("earth rotation (horizontal, heading unknown)", f"{names['x']}/{names['y']}",
                                      [(s, e.horizontal) for s, e in c.earth], GYRO_SCALE_UNIT))
        other.append(combine_sections("earth rotation (total, all gyros)", "HJ*",
                                      [(s, e.total) for s, e in c.earth], GYRO_SCALE_UNIT))
    for channel, parts in sorted(c.gravity.items()):
        by_channel[channel].append(combine_sections("gravity", channel,
                                                    [(s, _gravity_as_sections(g)) for s, g in parts], ACC_SCALE_UNIT))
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
                                        else 2 if m.method in MULTIPOSITION.values() else 1))
            axes.append(_axis(channel, methods[0], methods[1] if len(methods) > 1 else None))
    return axes, other
