"""The per-channel self-noise analyses as module-level functions, so that worker processes can run them."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from pydantic import BaseModel

from analysis.io import Segment
from analysis.self_noise import (
    TemperatureSegment,
    analyze_allan,
    analyze_ord,
    analyze_psd,
    analyze_temperature,
)


def noise_of_channel(kind: str, run_dir: Path, channel: str, segments: Sequence[Segment] | None,
                     scale: float, recordings: Sequence[TemperatureSegment]) -> BaseModel:
    """Allan deviation, PSD, ORD or temperature dependence of one channel of a run."""
    if kind == "allan":
        return analyze_allan([run_dir], channel, segments, scale=scale)
    if kind == "psd":
        return analyze_psd([run_dir], channel, segments, scale=scale)
    if kind == "ord":
        return analyze_ord([run_dir], channel, segments, scale=scale)
    return analyze_temperature([run_dir], channel, recordings, scale=scale)
