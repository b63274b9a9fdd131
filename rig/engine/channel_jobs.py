"""The per-channel self-noise analyses as module-level functions, so that worker processes can run them."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from pydantic import BaseModel

from analysis.io import Segment, clear_cache
from analysis.self_noise import (
    TemperatureSegment,
    analyze_allan,
    analyze_ord,
    analyze_psd,
    analyze_temperature,
)
from rig.engine import channel_pool


def noise_of_channel(kind: str, run_dir: Path, channel: str, segments: Sequence[Segment] | None,
                     scale: float, recordings: Sequence[TemperatureSegment],
                     measuring_range: float | None = None) -> BaseModel:
    """Allan deviation, PSD, ORD or temperature dependence of one channel of a run.

    In a worker process the channel's reads are forgotten afterwards: the worker's next job is as
    likely to be another channel, and a worker lives as long as the rig's process (a TUI session).
    """
    try:
        if kind == "allan":
            return analyze_allan([run_dir], channel, segments, scale=scale)
        if kind == "psd":
            return analyze_psd([run_dir], channel, segments, scale=scale)
        if kind == "ord":
            return analyze_ord([run_dir], channel, segments, scale=scale, full_scale_peak=measuring_range,
                               clip_source="the model's measuring range (sensor inventory data sheet)")
        return analyze_temperature([run_dir], channel, recordings, scale=scale)
    finally:
        if channel_pool.in_worker:
            clear_cache()
