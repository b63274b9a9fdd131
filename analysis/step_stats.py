"""From measured step heights to per-step scale factors, outlier rejection and summary statistics.

Shared by the tilt-table and step-table analyses: both measure one signed height per table movement and
divide its magnitude by the known input (an angle or a displacement).
"""

from __future__ import annotations

from collections.abc import Sequence
from datetime import UTC, datetime

import numpy as np
from pydantic import BaseModel

from analysis.io import AnalysisInputError, Piece
from analysis.motion import robust_inliers
from analysis.results import StepCalibrationResult, StepFigure, StepValue
from analysis.uncertainty import TypeA, UncertaintyBudget, type_a


class StepSummary(BaseModel):
    """Statistics of the accepted per-step scale factors."""

    stats: TypeA
    n_rejected: int
    mean_abs_height: float
    sf_positive: float | None
    sf_negative: float | None
    n_positive: int
    n_negative: int


def iso(t: float) -> str:
    """UNIX seconds as an ISO 8601 UTC string (millisecond precision)."""
    return datetime.fromtimestamp(t, UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


#: two neighbouring step sizes more than this factor apart are two set-ups, not scatter (the tilt table's
#: steps scatter by 0.2 %, the manual step table's by a few per cent; the temperature set-up's steps
#: are 3× the lever's)
MIXED_SIZE_RATIO = 1.5


def mixed_sizes(mags: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The two groups of step sizes when ``mags`` (per-step heights, signed by the movement) holds two,
    each of at least three steps and a tenth of them; None when they are one set of steps (a few bumps
    or go-and-returns are outliers, left to the outlier test)."""
    pos = np.sort(mags[mags > 0])
    least = max(3, int(np.ceil(0.1 * pos.size)))
    if pos.size < 2 * least:
        return None
    ratios = pos[1:] / pos[:-1]
    i = int(np.argmax(ratios))
    if ratios[i] < MIXED_SIZE_RATIO or i + 1 < least or pos.size - (i + 1) < least:
        return None
    return pos[: i + 1], pos[i + 1:]


def finalize_steps(
    steps: Sequence[StepValue], input_value: float, outlier_sigma: float, outlier_rel: float,
    height_unit: str = "",
) -> list[StepValue]:
    """Per-step scale factor sign·height/input, then reject gross outliers.

    ``sign`` is the direction of the movement from its detection peak, not the sign of the measured
    height: a noisy height is then not folded to its magnitude (which would bias a noisy mean upwards),
    and a height of the wrong sign gives a negative value that the outlier test removes.

    A movement whose height is off the median by more than ``outlier_sigma`` robust standard deviations
    and by more than ``outlier_rel`` of the median is not a regular table step (a bump, a go-and-return,
    a step of another size); it stays in the list with its reason but is left out of the mean.
    """
    out = [s.model_copy() for s in steps]
    measured = [i for i, s in enumerate(out) if s.height is not None and s.reason is None]
    for i in measured:
        out[i].scale_factor = out[i].sign * (out[i].height or 0.0) / input_value
    mags = np.array([out[i].sign * (out[i].height or 0.0) for i in measured])
    # steps of two sizes are recordings of two set-ups mixed (another lever, another step height): the
    # outlier test would keep the larger group, whichever it is, and divide it by the wrong input
    if (groups := mixed_sizes(mags)) is not None:
        small, large = groups
        u = f" {height_unit}" if height_unit else ""
        raise AnalysisInputError(
            f"the {len(mags)} movements fall into two sizes: {small.size} of about {np.median(small):.4g}{u} "
            f"and {large.size} of about {np.median(large):.4g}{u} (a factor {np.median(large) / np.median(small):.3g}):"
            " recordings of two set-ups (another lever, table or step height) are mixed; select one set-up's "
            "data (a run directory with --segment, or the files of one recording)")
    ok = robust_inliers(mags, outlier_sigma, outlier_rel)
    med = float(np.median(mags)) if mags.size else 0.0
    for i, good in zip(measured, ok, strict=True):
        if good:
            out[i].accepted = True
        else:
            out[i].accepted = False
            out[i].reason = (f"height {out[i].sign * (out[i].height or 0.0):.6g} (signed by the movement's "
                             f"direction) is an outlier against the median "
                             f"{med:.6g} (> {outlier_sigma:g} robust σ and > {outlier_rel:.0%})")
    return out


def summarise(steps: Sequence[StepValue], channel: str) -> StepSummary:
    """Mean, std (ddof = 1) and n of the accepted scale factors; error when there are none."""
    acc = [s for s in steps if s.accepted and s.scale_factor is not None]
    if not acc:
        found = len(steps)
        reasons = sorted({s.reason for s in steps if s.reason})
        detail = f"; {found} movement(s) found but none usable: " + "; ".join(reasons) if found else ""
        raise AnalysisInputError(f"channel {channel}: no table steps found{detail}")
    sf = np.array([s.scale_factor for s in acc], dtype=np.float64)
    pos = [s.scale_factor for s in acc if s.sign > 0 and s.scale_factor is not None]
    neg = [s.scale_factor for s in acc if s.sign < 0 and s.scale_factor is not None]
    return StepSummary(
        stats=type_a(sf),
        n_rejected=len(steps) - len(acc),
        mean_abs_height=float(np.mean([s.sign * (s.height or 0.0) for s in acc])),
        sf_positive=float(np.mean(pos)) if pos else None,
        sf_negative=float(np.mean(neg)) if neg else None,
        n_positive=len(pos),
        n_negative=len(neg),
    )


class Shift(BaseModel):
    """Mean paired change of the scale factor between two analyses, and its standard error."""

    mean: float
    se: float | None
    n: int


def paired_shift(reference: Sequence[StepValue], other: Sequence[StepValue]) -> Shift | None:
    """Mean change of the scale factor between two analyses of the same steps, matched by peak time.

    Used for the flat-definition component of the budget: the same movements (same detection, hence
    identical peak times) measured with a wider guard. Only steps accepted in both count; None when
    there is no common step.
    """
    ref = {s.time: s.scale_factor for s in reference if s.accepted and s.scale_factor is not None}
    diffs = np.array([s.scale_factor - ref[s.time] for s in other
                      if s.accepted and s.scale_factor is not None and s.time in ref])
    if diffs.size == 0:
        return None
    se = float(diffs.std(ddof=1) / np.sqrt(diffs.size)) if diffs.size > 1 else None
    return Shift(mean=float(diffs.mean()), se=se, n=int(diffs.size))


def shift_note(shift: Shift) -> str:
    """Budget note for a guard-sensitivity line: what was compared and how noisy the comparison is."""
    se = "" if shift.se is None else f" (standard error {shift.se:.3g})"
    return (f"mean change of the scale factor with a doubled guard over {shift.n} steps{se}; taken whole as "
            "a rectangular half-width, which in noisy data counts some noise twice (conservative)")


def step_result(
    method: str,
    channel: str,
    summ: StepSummary,
    steps: list[StepValue],
    pieces: Sequence[Piece],
    *,
    unit: str,
    input_value: float,
    input_unit: str,
    height_unit: str,
    budget: UncertaintyBudget,
    parameters: dict[str, float | int | str | None],
    notes: list[str],
    figure: StepFigure | None,
) -> StepCalibrationResult:
    """The result model both table methods return, filled from their step summary."""
    return StepCalibrationResult(
        method=method, channel=channel, scale_factor=summ.stats.mean, std=summ.stats.std, n_steps=summ.stats.n,
        n_rejected=summ.n_rejected, unit=unit, input_value=input_value, input_unit=input_unit,
        height_unit=height_unit, mean_abs_height=summ.mean_abs_height,
        scale_factor_positive=summ.sf_positive, scale_factor_negative=summ.sf_negative,
        n_positive=summ.n_positive, n_negative=summ.n_negative,
        sampling_rates=sorted({p.sampling_rate for p in pieces}), steps=steps, uncertainty=budget,
        parameters=parameters, notes=notes, figure=figure,
    )
