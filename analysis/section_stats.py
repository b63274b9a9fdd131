"""Type A of a mean over the sections of a quiet recording, when the sections are not independent.

The paper's earth-rotation and gravity results average 60 s sections. The sensor's slow noise (bias
instability, random walk: minutes to hours) makes neighbouring sections alike, so s/√n of the sections
is far too small: two quiet streams of one run differed by 5-10 of those. The method of batch means
takes that in: the sections are grouped into contiguous batches (:data:`BATCHES` per stream, each
hours long on a paper-length record), and the scatter of the batch means gives u = s_b/√m with m − 1
degrees of freedom. Batches of different streams are different batches, so the between-stream
scatter is in it. The larger of that and the sections' s/√n is the Type A.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from pydantic import BaseModel

from analysis.uncertainty import TypeA, type_a

#: batches per stream; fewer when a stream has fewer than :data:`MIN_PER_BATCH` sections per batch
BATCHES = 8
MIN_PER_BATCH = 5


class SectionTypeA(BaseModel):
    """The Type A of a mean of sections, and how it was found."""

    stats: TypeA  # mean of all sections, u and its degrees of freedom as used
    n_batches: int
    batch_u: float | None  # s_b/√m of the batch means (None: too few sections for two batches)
    section_u: float | None  # s/√n of the sections, as if they were independent
    note: str


def batch_means(values: np.ndarray) -> np.ndarray:
    """Means of :data:`BATCHES` contiguous, equal batches of one stream's sections (the tail that does
    not fill a batch joins the last one)."""
    n = values.size
    m = min(BATCHES, n // MIN_PER_BATCH)
    if m < 1:
        return np.empty(0)
    edges = (np.arange(m + 1) * (n // m)).astype(int)
    edges[-1] = n
    return np.array([values[a:b].mean() for a, b in zip(edges[:-1], edges[1:], strict=True)])


def section_type_a(streams: Sequence[Sequence[float] | np.ndarray]) -> SectionTypeA:
    """Type A of the mean of every section of ``streams`` (each a stream's per-section values in time
    order). The mean weighs every section alike."""
    arrays = [np.asarray(s, dtype=np.float64) for s in streams if len(s)]
    if not arrays:
        raise ValueError("no sections")
    every = np.concatenate(arrays)
    naive = type_a(every)
    batches = np.concatenate([batch_means(a) for a in arrays])
    m = int(batches.size)
    batch_u = float(batches.std(ddof=1) / math.sqrt(m)) if m >= 2 else None
    section_u = naive.u
    if batch_u is not None and (section_u is None or batch_u > section_u):
        stats = naive.model_copy(update={"u": batch_u, "dof": m - 1})
        note = (f"batch means: {m} contiguous batches of the sections ({len(arrays)} stream(s)), s_b/√m = "
                f"{batch_u:.4g} with {m - 1} degrees of freedom; the sections' s/√n = "
                f"{section_u:.3g} would take correlated sections as independent")
    else:
        stats = naive
        note = (f"s/√n of {naive.n} sections" + (f" (batch means of {m} batches: {batch_u:.3g})"
                                                   if batch_u is not None else ""))
    return SectionTypeA(stats=stats, n_batches=m, batch_u=batch_u, section_u=section_u, note=note)
