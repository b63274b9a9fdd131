"""The per-channel self-noise analyses as module-level functions, so that worker processes can run them.

A method run channel by channel names its job in the registry (``MethodSpec.channel_job``);
:func:`noise_of_channel` is what the worker pool is given, and runs the job the registry names.
"""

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
from rig.methods.registry import method
from rig.methods.spec import resolve


def noise_of_channel(kind: str, run_dir: Path, channel: str, segments: Sequence[Segment] | None,
                     scale: float, recordings: Sequence[TemperatureSegment],
                     measuring_range: float | None = None) -> BaseModel:
    """Method ``kind``'s analysis (its registry ``channel_job``) of one channel of a run.

    In a worker process the channel's reads are forgotten afterwards: the worker's next job is as
    likely to be another channel, and a worker lives as long as the rig's process (a TUI session).
    """
    job_path = method(kind).channel_job
    if job_path is None:
        raise ValueError(f"analysis {kind!r} is not run channel by channel")
    try:
        job = resolve(job_path)
        result: BaseModel = job(run_dir, channel, segments, scale, recordings, measuring_range)
        return result
    finally:
        if channel_pool.in_worker:
            clear_cache()


def allan(run_dir: Path, channel: str, segments: Sequence[Segment] | None, scale: float,
          recordings: Sequence[TemperatureSegment], measuring_range: float | None) -> BaseModel:
    """The Allan deviation and noise types of one channel."""
    return analyze_allan([run_dir], channel, segments, scale=scale)


def psd(run_dir: Path, channel: str, segments: Sequence[Segment] | None, scale: float,
        recordings: Sequence[TemperatureSegment], measuring_range: float | None) -> BaseModel:
    """The PSD of one channel."""
    return analyze_psd([run_dir], channel, segments, scale=scale)


def operating_range(run_dir: Path, channel: str, segments: Sequence[Segment] | None, scale: float,
        recordings: Sequence[TemperatureSegment], measuring_range: float | None) -> BaseModel:
    """The operating range of one channel, clipped at the model's measuring range."""
    return analyze_ord([run_dir], channel, segments, scale=scale, full_scale_peak=measuring_range,
                       clip_source="the model's measuring range (sensor inventory data sheet)")


def temperature(run_dir: Path, channel: str, segments: Sequence[Segment] | None, scale: float,
                recordings: Sequence[TemperatureSegment], measuring_range: float | None) -> BaseModel:
    """The temperature dependence of one channel's self-noise over the recordings."""
    return analyze_temperature([run_dir], channel, recordings, scale=scale)
