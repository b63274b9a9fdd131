"""GUM uncertainty budgets (JCGM 100:2008): components, combination, k = 2 expansion, rounding.

A budget is a list of input quantities x_i, each with a standard uncertainty u(x_i) derived from how it
is quoted (a tolerance with a rectangular distribution, an expanded uncertainty from a certificate, the
scatter of repeated observations) and a sensitivity coefficient c_i = ∂y/∂x_i. Inputs are treated as
uncorrelated, so u_c(y)² = Σ (c_i·u(x_i))² (GUM eq. 10). The expanded uncertainty is U = k·u_c with
k = 2 (≈ 95 % for a normal distribution); the effective degrees of freedom (Welch–Satterthwaite, GUM
G.4.1) and the Student-t factor they imply are reported alongside so a reader can judge whether k = 2
is adequate.

Rounding (GUM 7.2.6, EA-4/02): U is given to two significant digits, rounded to nearest (half up),
and the value is rounded to the same decimal place. With two digits, rounding to nearest never lowers
U by more than 4.8 %, which is inside EA-4/02's 5 % allowance, so no upward rounding rule is needed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from decimal import ROUND_HALF_UP, Decimal
from typing import Literal

import numpy as np
from pydantic import BaseModel

Distribution = Literal["normal", "rectangular", "triangular", "u-shaped"]

#: divisor that turns a half-width of each distribution into a standard uncertainty (GUM 4.3.7–4.3.9)
DIVISORS: dict[str, float] = {"rectangular": math.sqrt(3.0), "triangular": math.sqrt(6.0), "u-shaped": math.sqrt(2.0)}

STATEMENT_K2 = (
    "The reported expanded uncertainty of measurement is stated as the standard uncertainty of "
    "measurement multiplied by the coverage factor k = 2, which for a normal distribution corresponds "
    "to a coverage probability of approximately 95 %. Where the effective degrees of freedom are few, "
    "the coverage factor is the Student t-factor for 95 % instead, as each result states."
)


#: effective degrees of freedom from which k = 2 is kept; below, the Student factor for 95.45 % is used
MIN_DOF_FOR_K2 = 30.0


def statement_for(k: float, dof_eff: float | None) -> str:
    """The coverage statement of one result (EA-4/02 wording; the t-factor where ν_eff is small)."""
    if dof_eff is None or k <= 2.0:
        return STATEMENT_K2.split(" Where")[0]
    return ("The reported expanded uncertainty of measurement is stated as the standard uncertainty of "
            f"measurement multiplied by the coverage factor k = {k:.2f}, the Student t-factor for a "
            f"coverage probability of approximately 95 % with ν_eff = {dof_eff:.0f} effective degrees of freedom.")


class UncertaintyComponent(BaseModel):
    """One input quantity of the budget and what it contributes to the result."""

    name: str
    type: Literal["A", "B"]
    value: float  # estimate x_i of the input quantity, in ``unit``
    unit: str
    quoted: float  # as stated: half-width a, expanded U, or standard deviation of the mean
    distribution: Distribution
    divisor: float  # u(x_i) = quoted / divisor
    standard_uncertainty: float  # u(x_i), in ``unit``
    sensitivity: float  # c_i = ∂y/∂x_i, in (result unit) per ``unit``
    contribution: float = 0.0  # |c_i|·u(x_i), in the result unit
    relative: float = 0.0  # contribution / |y|
    dof: float | None = None  # degrees of freedom; None means infinite (Type B taken as exact)
    note: str = ""


class UncertaintyBudget(BaseModel):
    """A complete budget: components, combined and expanded uncertainty, and the rounded result."""

    measurand: str
    value: float
    unit: str
    components: list[UncertaintyComponent]
    combined: float  # u_c(y)
    relative_combined: float
    dof_eff: float | None  # Welch–Satterthwaite; None = infinite
    k: float
    k_t95: float | None  # Student t_95(ν_eff), for information (None when ν_eff is infinite)
    expanded: float  # U = k·u_c
    relative_expanded: float
    rounded_value: float
    rounded_expanded: float
    decimals: int  # decimal place of the rounding (negative: tens, hundreds, ...)
    result: str  # "201080 ± 250"
    statement: str = STATEMENT_K2


class TypeA(BaseModel):
    """Statistics of n repeated observations (GUM 4.2)."""

    mean: float
    std: float | None  # sample standard deviation, ddof = 1 (None for n < 2)
    n: int
    u: float | None  # standard uncertainty of the mean s/√n
    dof: int


def rectangular(half_width: float) -> float:
    """Standard uncertainty of a quantity known to lie within ±``half_width`` (uniform)."""
    return abs(half_width) / DIVISORS["rectangular"]


def triangular(half_width: float) -> float:
    """Standard uncertainty of a triangular distribution of half-width ``half_width``."""
    return abs(half_width) / DIVISORS["triangular"]


def normal(expanded: float, k: float = 2.0) -> float:
    """Standard uncertainty from an expanded uncertainty stated with coverage factor ``k``."""
    return abs(expanded) / k


def type_a(values: Sequence[float] | np.ndarray) -> TypeA:
    """Mean, sample standard deviation (ddof = 1) and the standard uncertainty of the mean s/√n."""
    v = np.asarray(values, dtype=np.float64)
    n = int(v.size)
    if n == 0:
        raise ValueError("type_a needs at least one observation")
    mean = float(v.mean())
    if n < 2:
        return TypeA(mean=mean, std=None, n=n, u=None, dof=0)
    s = float(v.std(ddof=1))
    return TypeA(mean=mean, std=s, n=n, u=s / math.sqrt(n), dof=n - 1)


def component(
    name: str,
    value: float,
    unit: str,
    quoted: float,
    distribution: Distribution,
    sensitivity: float,
    *,
    divisor: float | None = None,
    dof: float | None = None,
    type: Literal["A", "B"] = "B",
    note: str = "",
) -> UncertaintyComponent:
    """A budget line. ``divisor`` defaults to the distribution's (normal: 1, i.e. ``quoted`` is u)."""
    if divisor is None:
        divisor = DIVISORS.get(distribution, 1.0)
    return UncertaintyComponent(
        name=name, type=type, value=value, unit=unit, quoted=abs(quoted), distribution=distribution,
        divisor=divisor, standard_uncertainty=abs(quoted) / divisor, sensitivity=sensitivity,
        dof=dof, note=note,
    )


def type_a_component(name: str, stats_a: TypeA, unit: str, *, note: str = "") -> UncertaintyComponent:
    """The repeatability line of a budget whose result is the mean of the observations (c = 1)."""
    if not note and stats_a.std is not None:
        note = f"s/√n with s = {stats_a.std:.6g}, n = {stats_a.n}"
    return component(
        name, stats_a.mean, unit, stats_a.u or 0.0, "normal", 1.0,
        divisor=1.0, dof=float(stats_a.dof), type="A", note=note,
    )


def welch_satterthwaite(contributions: Sequence[float], dofs: Sequence[float | None]) -> float | None:
    """ν_eff = u_c⁴ / Σ(u_i⁴/ν_i) (GUM G.2b); None (infinite) when every finite-ν term is zero."""
    u = np.asarray(contributions, dtype=np.float64)
    uc4 = float(np.sum(u**2)) ** 2
    denom = sum(ui**4 / nu for ui, nu in zip(u, dofs, strict=True) if nu is not None and nu > 0 and ui > 0)
    if denom == 0.0 or uc4 == 0.0:
        return None
    return uc4 / denom


def round_result(value: float, expanded: float, digits: int = 2) -> tuple[float, float, int]:
    """Round U to ``digits`` significant digits (half up) and ``value`` to the same decimal place.

    Returns (rounded value, rounded U, decimals), decimals being the ``round()`` argument (negative for
    tens, hundreds). A non-finite or zero U leaves the value unrounded (decimals = 15).
    """
    if not math.isfinite(expanded) or expanded <= 0.0 or not math.isfinite(value):
        return value, expanded, 15
    u_dec = Decimal(repr(float(expanded)))
    exponent = u_dec.adjusted() - (digits - 1)
    quantum = Decimal(1).scaleb(exponent)
    u_r = u_dec.quantize(quantum, rounding=ROUND_HALF_UP)
    if u_r.adjusted() > u_dec.adjusted():  # 9.96 -> 10.0: keep two significant digits
        exponent += 1
        quantum = Decimal(1).scaleb(exponent)
        u_r = u_dec.quantize(quantum, rounding=ROUND_HALF_UP)
    v_r = Decimal(repr(float(value))).quantize(quantum, rounding=ROUND_HALF_UP)
    return float(v_r), float(u_r), -exponent


def format_result(value: float, expanded: float, decimals: int) -> str:
    """``"201080 ± 250"`` with as many decimals as the rounding kept."""
    d = max(decimals, 0)
    return f"{value:.{d}f} ± {expanded:.{d}f}"


def combine(
    measurand: str,
    value: float,
    unit: str,
    components: Sequence[UncertaintyComponent],
    *,
    k: float = 2.0,
) -> UncertaintyBudget:
    """Combine uncorrelated components into u_c, ν_eff, U = k·u_c and the rounded result."""
    lines: list[UncertaintyComponent] = []
    for c in components:
        contrib = abs(c.sensitivity) * c.standard_uncertainty
        rel = contrib / abs(value) if value else float("nan")
        lines.append(c.model_copy(update={"contribution": contrib, "relative": rel}))
    contribs = [c.contribution for c in lines]
    uc = math.sqrt(sum(x * x for x in contribs))
    nu = welch_satterthwaite(contribs, [c.dof for c in lines])
    from scipy import stats  # here, not at the top: every rig command imports the result formatting below

    k_t = float(stats.t.ppf(0.975, nu)) if nu is not None else None
    # k = 2 promises about 95 % (95.45 %, normal) only with enough effective degrees of freedom (GUM G.6.4,
    # EA-4/02 annex E): below MIN_DOF_FOR_K2 (a Type A of a handful of batches) the t-factor of that
    # coverage is used instead
    if k == 2.0 and nu is not None and nu < MIN_DOF_FOR_K2:
        k = float(stats.t.ppf(1.0 - 0.0455 / 2.0, nu))
    big_u = k * uc
    rv, ru, dec = round_result(value, big_u)
    return UncertaintyBudget(
        measurand=measurand, value=value, unit=unit, components=lines, combined=uc,
        relative_combined=uc / abs(value) if value else float("nan"), dof_eff=nu, k=k, k_t95=k_t,
        expanded=big_u, relative_expanded=big_u / abs(value) if value else float("nan"),
        rounded_value=rv, rounded_expanded=ru, decimals=dec, result=format_result(rv, ru, dec),
        statement=statement_for(k, nu),
    )
