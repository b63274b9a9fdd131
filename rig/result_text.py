"""How a result is shown: which value of a result file is its headline, and the one rounding rule.

Every place that prints a result (the run summary, ``rig show``, ``rig history``, the TUI's History,
the certificate's tables) takes it from :func:`shown_results` and prints it with :func:`value_text`,
so one result reads the same everywhere. The rounding is the certificate's (GUM 7.2.6, EA-4/02,
:func:`analysis.uncertainty.round_result`): U to two significant digits, the value to the same
decimal place. A one-orientation earth-rotation result is shown by its vertical gyro, the one whose
factor has a U and a limit; its "total" over all gyros is in the result file for whoever asks.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from analysis.uncertainty import format_result, round_result


def value_text(value: float, expanded: float | None, *, digits: int = 6) -> str:
    """``201900 ± 2100``: U to two significant digits and the value to the same decimal place; a
    value without U to ``digits`` significant digits."""
    if expanded is None or not math.isfinite(expanded) or expanded <= 0:
        return significant(value, digits)
    return format_result(*round_result(value, expanded))


def significant(x: float, digits: int = 2) -> str:
    """``x`` to ``digits`` significant digits, without an exponent where that stays readable."""
    if not math.isfinite(x) or x == 0:
        return f"{x:g}"
    e = math.floor(math.log10(abs(x)))
    if -7 <= e < 7:
        return f"{round(x, digits - 1 - e):.{max(digits - 1 - e, 0)}f}"
    return f"{x:.{digits - 1}e}"


def ratio_text(x: float) -> str:
    """A ratio such as Δ/U_c or drift/U_c: signed, two decimals."""
    return f"{x:+.2f}"


@dataclass(frozen=True)
class Shown:
    """One value of a result as every display shows it."""

    channel: str
    value: float
    expanded: float | None  # U; None: indicative (no uncertainty stated, no verdict)
    unit: str
    k: float | None = None

    def text(self) -> str:
        """``HJZ 201900 ± 2100 counts/(rad/s)``."""
        return f"{self.channel} {value_text(self.value, self.expanded)} {self.unit}".rstrip()


def _number(x: Any) -> float | None:
    return float(x) if isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) else None


def _one(channel: str, part: dict[str, Any], unit: str) -> Shown | None:
    """A scale factor with its budget (``uncertainty``), as analyses write them, or with its
    ``expanded_uncertainty``, as the journal's summary of an analysis has it."""
    value = _number(part.get("scale_factor"))
    if value is None:
        return None
    raw_budget = part.get("uncertainty")
    budget: dict[str, Any] = raw_budget if isinstance(raw_budget, dict) else {}
    expanded = _number(budget.get("expanded") if budget else part.get("expanded_uncertainty"))
    expanded = None if part.get("indicative") or expanded is None or expanded <= 0 else expanded
    return Shown(channel, value, expanded, str(budget.get("unit") or unit), _number(budget.get("k")))


def shown_results(payload: dict[str, Any], channel: str | None = None) -> list[Shown]:
    """The scale factors a result file's content shows, each with its U: a table or gravity result's
    one factor, an earth-rotation result's vertical gyro, a multi-position result's gyros or
    accelerometers; none for
    a result without a scale factor (noise: :mod:`rig.noise_text`)."""
    unit = str(payload.get("unit") or "")
    if isinstance(payload.get("vertical"), dict):  # earth rotation, one orientation
        z = (payload.get("channels") or {}).get("z") if isinstance(payload.get("channels"), dict) else None
        one = _one(str(z or "HJZ"), payload["vertical"], unit)
        return [one] if one is not None else []
    for triad in ("gyros", "accelerometers"):  # several orientations: earth rotation, gravity
        if isinstance(payload.get(triad), dict):
            out = [_one(str(ch), part, unit) for ch, part in payload[triad].items() if isinstance(part, dict)]
            return [s for s in out if s is not None]
    one = _one(str(channel or payload.get("channel") or ""), payload, unit)
    return [one] if one is not None else []


def row_payload(row: dict[str, Any]) -> dict[str, Any] | None:
    """The result file's content that a run index row keeps, None if it has none."""
    try:
        payload = json.loads(row.get("json") or "null")
    except (TypeError, ValueError):
        return None
    return payload if isinstance(payload, dict) else None


def shown_of_row(row: dict[str, Any]) -> list[Shown]:
    """What a run index row of a result shows: read from the result file's content it keeps (so an
    index written before the headline rule shows the same), else from its value columns."""
    payload = row_payload(row)
    if payload is not None:
        return shown_results(payload, row.get("channel"))
    value = _number(row.get("value"))
    if value is None:
        return []
    return [Shown(str(row.get("channel") or ""), value, _number(row.get("uncertainty")), str(row.get("unit") or ""))]


__all__ = ["Shown", "ratio_text", "row_payload", "shown_of_row", "shown_results", "significant", "value_text"]
