"""Results of one quantity from several parts (positions, streams, runs) pooled into one, as the paper
does (sections 2.1 and 2.2): the observations of every part are one sample (its mean, its Type A), and
each Type B line, common to the parts (the geometry, the references), is counted once, not averaged down."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from analysis.uncertainty import UncertaintyBudget, UncertaintyComponent, combine


def pooled_budget(measurand: str, mean: float, unit: str, type_a_line: UncertaintyComponent | None,
                  budgets: Sequence[tuple[float, UncertaintyBudget]]) -> UncertaintyBudget:
    """The budget of the pooled ``mean``: ``type_a_line`` from all pooled observations; each Type B line
    once, from the part where it weighs most (``budgets``: each part's value and budget), rescaled to the
    pooled mean when it is a relative effect (an absolute line, in the result's ``unit``, stays)."""
    lines: list[UncertaintyComponent] = [type_a_line] if type_a_line is not None else []
    best: dict[str, tuple[float, UncertaintyComponent, float]] = {}
    for value, b in budgets:
        for comp in b.components:
            if comp.type == "A":
                continue
            if comp.name not in best or comp.relative > best[comp.name][0]:
                best[comp.name] = (comp.relative, comp, value)
    for _, comp, value in best.values():
        scale = 1.0 if comp.unit == unit else mean / value
        lines.append(comp.model_copy(update={"sensitivity": comp.sensitivity * scale}))
    return combine(measurand, mean, unit, lines)


def identical_parts(per: Sequence[np.ndarray]) -> tuple[int, int] | None:
    """The first two parts with the same observations to the last bit, None if there are none. Two
    recordings never give that: such parts are one recording analysed twice or a copied run, and
    pooling them would shrink the Type A line by √2 with no new data."""
    for i in range(len(per)):
        for j in range(i + 1, len(per)):
            if per[i].size and np.array_equal(per[i], per[j]):
                return i, j
    return None


def pooled_sample(per: Sequence[np.ndarray]) -> tuple[np.ndarray, float, float | None]:
    """Every part's observations as one sample: (the values, their mean, their standard deviation, None
    for one value); the mean of no values is NaN."""
    values = np.concatenate(per) if len(per) else np.array([])
    mean = float(values.mean()) if values.size else float("nan")
    std = float(values.std(ddof=1)) if values.size > 1 else None
    return values, mean, std


__all__ = ["identical_parts", "pooled_budget", "pooled_sample"]
