"""Self-noise analyses of one channel of a recording, selected by segments: the entry points for the
engine's ``analyze`` step, the certificate and ``rig analyze``.

``sources`` are miniSEED files, folders or a run directory (its ``data/`` SDS archive); ``segments``
are the labelled windows to use (e.g. the run's ``noise/*`` segments), or None for all data.
``scale`` is the channel's scale factor in counts per rad/s (HJ*) or per m/s² (HN*): results are
then in SI; without it they are in counts.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from pydantic import BaseModel

from analysis.allan import AllanResult, DataType, Progress, TauSpec, allan_deviation
from analysis.io import AnalysisInputError, Piece, Segment, read_channel, require_live
from analysis.noise_types import NoiseTypes, Quantity, identify_noise
from analysis.ord import OperatingRange, operating_range
from analysis.paper_settings import TEMPERATURE_SEGMENT_SECONDS
from analysis.psd import (
    PAPER_LOWPASS_HZ,
    PAPER_OVERLAP,
    PAPER_SEGMENT_SECONDS,
    Comb,
    Peak,
    PsdResult,
    peaks_and_comb,
    welch_psd,
)
from analysis.selection import pieces_in, span
from analysis.temperature_dependence import (
    PAPER_CENTRES,
    TemperatureDependence,
    TemperatureRecording,
    temperature_dependence,
)

Sources = Sequence[str | Path]


def channel_quantity(channel: str) -> Quantity | None:
    """rotation_rate for J channels (HJX …), acceleration for N channels (HNZ …), else None."""
    code = channel[1:2].upper()
    return "rotation_rate" if code == "J" else "acceleration" if code == "N" else None


def channel_unit(channel: str, scale: float | None) -> str:
    """The unit of results: counts without a scale factor, else rad/s or m/s²."""
    if scale is None:
        return "counts"
    return {"rotation_rate": "rad/s", "acceleration": "m/s^2"}.get(channel_quantity(channel) or "", "unit")


def load_pieces(sources: Sources, channel: str, segments: Sequence[Segment] | None = None) -> list[Piece]:
    """Contiguous pieces of ``channel`` inside ``segments`` (all data if None), live and at one rate."""
    pieces = read_channel(list(sources), channel, span(segments))
    if segments is not None:
        pieces = pieces_in(pieces, segments)
        if not pieces:
            labels = ", ".join(s.label for s in segments) or "(none)"
            raise AnalysisInputError(f"channel {channel}: no samples inside the segments {labels}")
    rates = {p.sampling_rate for p in pieces}
    if len(rates) > 1:
        raise AnalysisInputError(f"channel {channel}: sampling rate changes between pieces ({sorted(rates)})")
    require_live(max(pieces, key=lambda p: len(p.data)).data, channel)
    return pieces


class AllanAnalysis(BaseModel):
    allan: AllanResult
    noise: NoiseTypes


def analyze_allan(sources: Sources, channel: str, segments: Sequence[Segment] | None = None, *,
                  scale: float | None = None, taus: TauSpec = "octave", data_type: DataType = "rate",
                  progress: Progress | None = None) -> AllanAnalysis:
    """OADEV/MDEV with confidence intervals, noise-type sections and IEEE 952 coefficients."""
    pieces = load_pieces(sources, channel, segments)
    res = allan_deviation([p.data for p in pieces], pieces[0].sampling_rate, taus=taus, data_type=data_type,
                          scale=scale or 1.0, unit=channel_unit(channel, scale), progress=progress)
    return AllanAnalysis(allan=res, noise=identify_noise(res, channel_quantity(channel)))


class PsdAnalysis(BaseModel):
    psd: PsdResult
    peaks: list[Peak]
    comb: Comb | None


def psd_of_pieces(pieces: Sequence[Piece], channel: str, *, scale: float | None = None,
                  segment_seconds: float = PAPER_SEGMENT_SECONDS, overlap: float = PAPER_OVERLAP,
                  lowpass_hz: float | None = PAPER_LOWPASS_HZ, progress: Progress | None = None) -> PsdResult:
    """Welch PSD of already loaded pieces (in SI with ``scale``)."""
    return welch_psd([p.data for p in pieces], pieces[0].sampling_rate, segment_seconds=segment_seconds,
                     overlap=overlap, lowpass_hz=lowpass_hz, scale=scale or 1.0,
                     unit=channel_unit(channel, scale), progress=progress)


def analyze_psd(sources: Sources, channel: str, segments: Sequence[Segment] | None = None, *,
                scale: float | None = None, segment_seconds: float = PAPER_SEGMENT_SECONDS,
                overlap: float = PAPER_OVERLAP, lowpass_hz: float | None = PAPER_LOWPASS_HZ,
                min_prominence_db: float = 3.0, progress: Progress | None = None) -> PsdAnalysis:
    """Welch PSD (paper settings by default), its peaks and the ramp-peak comb."""
    pieces = load_pieces(sources, channel, segments)
    psd = psd_of_pieces(pieces, channel, scale=scale, segment_seconds=segment_seconds, overlap=overlap,
                        lowpass_hz=lowpass_hz, progress=progress)
    peaks, comb = peaks_and_comb(psd, min_prominence_db=min_prominence_db)
    return PsdAnalysis(psd=psd, peaks=peaks, comb=comb)


def first_seconds(pieces: Sequence[Piece], seconds: float) -> list[Piece]:
    """The first ``seconds`` of data (the paper cut every temperature recording to 55 min)."""
    out: list[Piece] = []
    left = seconds
    for p in pieces:
        n = int(round(left * p.sampling_rate))
        if n <= 0:
            break
        out.append(Piece(channel=p.channel, start=p.start, sampling_rate=p.sampling_rate, data=p.data[:n]))
        left -= min(n, len(p.data)) / p.sampling_rate
    return out


class TemperatureSegment(BaseModel):
    """A self-noise segment with its temperature (mean and standard deviation of the multimeter, °C)."""

    segment: Segment
    temperature: float
    temperature_std: float | None = None


def analyze_temperature(sources: Sources, channel: str, recordings: Sequence[TemperatureSegment], *,
                        scale: float | None = None, segment_seconds: float = TEMPERATURE_SEGMENT_SECONDS,
                        overlap: float = PAPER_OVERLAP, lowpass_hz: float | None = PAPER_LOWPASS_HZ,
                        length_seconds: float | None = None,
                        centres: Sequence[float] = PAPER_CENTRES) -> TemperatureDependence:
    """Median √PSD per half-octave against temperature, and the linear fits at ``centres``.

    Every recording is cut to ``length_seconds`` (default: the shortest), as in the paper.
    """
    pieces_of = [load_pieces(sources, channel, [r.segment]) for r in recordings]
    return temperature_of_pieces(pieces_of, recordings, channel, scale=scale, segment_seconds=segment_seconds,
                                 overlap=overlap, lowpass_hz=lowpass_hz, length_seconds=length_seconds,
                                 centres=centres)


def temperature_of_pieces(pieces_of: Sequence[Sequence[Piece]], recordings: Sequence[TemperatureSegment],
                          channel: str, *, scale: float | None = None,
                          segment_seconds: float = TEMPERATURE_SEGMENT_SECONDS, overlap: float = PAPER_OVERLAP,
                          lowpass_hz: float | None = PAPER_LOWPASS_HZ, length_seconds: float | None = None,
                          centres: Sequence[float] = PAPER_CENTRES) -> TemperatureDependence:
    """As ``analyze_temperature`` for recordings already loaded (one list of pieces per recording)."""
    if len(pieces_of) < 2:
        raise AnalysisInputError("temperature dependence needs recordings at two or more temperatures")
    length = length_seconds or min(sum(len(p.data) for p in ps) / ps[0].sampling_rate for ps in pieces_of)
    recs = []
    for pieces, r in zip(pieces_of, recordings, strict=True):
        cut_pieces = first_seconds(pieces, length)
        psd = psd_of_pieces(cut_pieces, channel, scale=scale, segment_seconds=segment_seconds, overlap=overlap,
                            lowpass_hz=lowpass_hz)
        recs.append(TemperatureRecording(label=r.segment.label, temperature=r.temperature,
                                         temperature_std=r.temperature_std, psd=psd))
    return temperature_dependence(recs, centres=centres)


def analyze_ord(sources: Sources, channel: str, segments: Sequence[Segment] | None = None, *,
                scale: float | None = None, full_scale_peak: float | None = None, clip_source: str = "given",
                segment_seconds: float = PAPER_SEGMENT_SECONDS, overlap: float = PAPER_OVERLAP,
                lowpass_hz: float | None = PAPER_LOWPASS_HZ) -> OperatingRange:
    """Operating range diagram: half-octave noise RMS against the clip level of a full-scale sine.

    ``full_scale_peak`` in the result's unit; by default the recorder's int32 full scale.
    """
    pieces = load_pieces(sources, channel, segments)
    psd = psd_of_pieces(pieces, channel, scale=scale, segment_seconds=segment_seconds, overlap=overlap,
                        lowpass_hz=lowpass_hz)
    if full_scale_peak is None:
        peak = (2**31 - 1) / (scale or 1.0)
        source = "int32 recorder full scale (2^31-1 counts); the sensor's own range was not given"
    else:
        peak, source = full_scale_peak, clip_source
    return operating_range(psd, peak, quantity=channel_quantity(channel), clip_source=source)
