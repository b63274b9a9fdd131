"""Choosing the data to analyse: a run's segments (by label pattern) applied to the pieces of a channel.

The one selection every analysis uses (the engine's analysis steps and ``rig analyze`` alike): the
segments whose labels match a shell-style pattern, their windows merged where they overlap or touch,
and the samples inside those windows. Merging keeps every sample once: ``tilt/HJY/*`` matches both a
position (``tilt/HJY/pos1``) and its steps (``tilt/HJY/pos1/step07``), and a segment closed and opened
again by ``rig resume`` ends where its continuation starts. Disjoint windows stay separate pieces, so
no Allan difference, PSD segment or tilt step spans the time between two segments.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from analysis.io import Piece, Segment

# the segment choice is imported by the command line to build its parser; the data side (numpy, and
# ObsPy through analysis.io) is imported by the functions that cut samples. Which segments each method
# reads by default is the method registry's (rig/methods/registry.py)


def select_segments(segments: Iterable[Segment], pattern: str) -> list[Segment]:
    """Segments whose label matches the shell-style ``pattern`` (``tilt/HJY/*``), in time order."""
    return sorted((s for s in segments if fnmatch.fnmatchcase(s.label, pattern)), key=lambda s: s.start)


def recordings(segments: Sequence[Segment]) -> list[tuple[str, list[Segment]]]:
    """The segments grouped into recordings, one per label (a label ``rig resume`` closed and opened
    again is one recording in several segments), in the order they started."""
    groups: dict[str, list[Segment]] = {}
    for s in sorted(segments, key=lambda s: s.start):
        groups.setdefault(s.label, []).append(s)
    return list(groups.items())


def split_recordings(segments: Sequence[Segment], pattern: str, one_recording: bool,
                     pool: bool = False) -> list[tuple[str, list[Segment]]]:
    """What a method analyses of the segments matching ``pattern``: for a method of one recording
    (``one_recording``) each recording apart, unless ``pool``; otherwise (or pooled) all matching
    segments as one selection named by the pattern."""
    chosen = select_segments(segments, pattern)
    groups = recordings(chosen)
    if pool or not one_recording or len(groups) <= 1:
        return [(groups[0][0] if len(groups) == 1 else pattern, chosen)]
    return groups


def merge_windows(segments: Iterable[Segment]) -> list[tuple[float, float]]:
    """The union of the segments' ``[start, end)`` windows as disjoint sorted intervals: windows that
    overlap or touch (one ends where the next starts) become one."""
    out: list[tuple[float, float]] = []
    for s in sorted(segments, key=lambda s: s.start):
        if out and s.start <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], s.end))
        else:
            out.append((s.start, s.end))
    return out


def segment_windows(segments: Sequence[Segment], pattern: str) -> list[tuple[float, float]]:
    """The merged windows of the segments matching ``pattern``."""
    return merge_windows(select_segments(segments, pattern))


#: seconds read on either side of the segments: whole records are read anyway, and ``cut`` takes
#: the exact samples
SPAN_MARGIN = 1.0


def span(segments: Sequence[Segment] | None, pattern: str | None = None) -> tuple[float, float] | None:
    """The time span (UNIX s, with a margin) that holds the segments matching ``pattern`` (all the
    segments without one): what to read for them. None (read everything) when nothing matches,
    so that the selection itself reports what is missing."""
    chosen = list(segments or []) if pattern is None else select_segments(segments or [], pattern)
    if not chosen:
        return None
    return min(s.start for s in chosen) - SPAN_MARGIN, max(s.end for s in chosen) + SPAN_MARGIN


def cut(pieces: Sequence[Piece], start: float, end: float) -> list[Piece]:
    """The parts of ``pieces`` inside ``[start, end)``."""
    import numpy as np

    from analysis.io import Piece

    out: list[Piece] = []
    # UNIX times near 1.7e9 s carry ~2.4e-7 s of float64 rounding (2.4e-5 samples at 100 Hz), so a
    # boundary meant to fall on a sample needs a tolerance well above that, here 1e-3 samples
    tol = 1e-3
    for p in pieces:
        i0 = max(0, int(np.ceil((start - p.start) * p.sampling_rate - tol)))
        i1 = min(len(p.data), int(np.ceil((end - p.start) * p.sampling_rate - tol)))
        if i1 > i0:
            out.append(
                Piece(channel=p.channel, start=p.start + i0 / p.sampling_rate,
                      sampling_rate=p.sampling_rate, data=p.data[i0:i1])
            )
    return out


def pieces_in(pieces: Sequence[Piece], segments: Sequence[Segment]) -> list[Piece]:
    """The parts of ``pieces`` inside the (merged) windows of ``segments``."""
    return [q for a, b in merge_windows(segments) for q in cut(pieces, a, b)]


def select_pieces(pieces: Sequence[Piece], segments: Sequence[Segment] | None, pattern: str | None) -> list[Piece]:
    """The parts of ``pieces`` inside the segments matching ``pattern``; all pieces without segments.

    Raises :class:`AnalysisInputError` when segments are given but none matches, or when no sample lies
    inside the matching windows.
    """
    from analysis.io import AnalysisInputError

    if segments is None or pattern is None:
        return list(pieces)
    chosen = select_segments(segments, pattern)
    if not chosen:
        labels = sorted({s.label for s in segments})
        shown = ", ".join(labels[:12]) + (" ..." if len(labels) > 12 else "")
        raise AnalysisInputError(f"no segment matches {pattern!r} (segments: {shown or 'none'})")
    out = pieces_in(pieces, chosen)
    if not out:
        ch = pieces[0].channel if pieces else "?"
        raise AnalysisInputError(f"channel {ch}: no samples inside the segments matching {pattern!r}")
    return out


def require_live_pieces(pieces: Sequence[Piece], channel: str) -> None:
    """Refuse an empty or constant ('nc') channel, looking at all its pieces together."""
    import numpy as np

    from analysis.io import AnalysisInputError, require_live

    if not pieces:
        raise AnalysisInputError(f"channel {channel}: no samples")
    require_live(np.concatenate([p.data for p in pieces]), channel)
