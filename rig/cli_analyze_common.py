"""What every ``rig analyze`` command shares: the input arguments, choosing a run directory's segments,
the run's own scale factor, parsing of list options, messages and progress on stderr, and the one JSON
object on stdout.

Inputs are miniSEED files, folders and/or run directories. For a run directory the journal's segments
select the data (``--segment PATTERN``, else the command's default patterns, the first that matches);
when none matches, the command is refused with the labels the run has: there is no fallback to all
data, since a tilt run analysed as a step run, or "self-noise" over table moves, gives nonsense with
exit 0. Segments are applied by :mod:`analysis.selection`, as in the engine's analysis steps.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, NamedTuple, cast

from analysis.selection import select_segments

if TYPE_CHECKING:
    from analysis.io import Segment

# analysis.io brings ObsPy and numpy: imported where a command reads data, not when the parser is built


def note(msg: str) -> None:
    """A message for the operator: stderr, so that stdout stays one JSON object with ``--json``."""
    print(msg, file=sys.stderr)


# ----------------------------------------------------------------------------------------- input
def add_inputs(p: argparse.ArgumentParser, default_pattern: str | None = None) -> None:
    """The positional inputs and the ``--segment`` and ``--json`` options of every analyze command."""
    p.add_argument("files", nargs="+", metavar="FILE", help="miniSEED file, folder or run directory")
    default = f" (default {default_pattern!r})" if default_pattern else " (default per method)"
    p.add_argument("--segment", default=None, metavar="PATTERN",
                   help=f"journal segments of a run directory to use, shell-style{default}")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")


class Selection(NamedTuple):
    """The segments of the run directories among the inputs (None: no run directory, all data) and the
    pattern that selects among them."""

    segments: list[Segment] | None
    pattern: str | None

    @property
    def chosen(self) -> list[Segment] | None:
        """The segments the pattern selects (None: all data)."""
        if self.segments is None or self.pattern is None:
            return None
        return select_segments(self.segments, self.pattern)


def select_run_segments(files: Sequence[str | Path], explicit: str | None, defaults: Sequence[str]) -> Selection:
    """The segments of the run directories among ``files`` and the pattern to apply: ``explicit``, else
    the first of ``defaults`` that matches. Refused when ``--segment`` is given without a run directory
    or when no pattern matches."""
    from analysis.io import AnalysisInputError
    from rig.run_segments import describe_labels, is_run_dir, load_segments, no_segments

    runs = [str(f) for f in files if is_run_dir(f)]
    if not runs:
        if explicit:
            raise AnalysisInputError(f"--segment {explicit!r} needs a run directory (one with journal.jsonl)")
        return Selection(segments=None, pattern=None)
    segments = [s for r in runs for s in load_segments(r)]
    patterns = [explicit] if explicit else list(defaults)
    for pat in patterns:
        chosen = select_segments(segments, pat)
        if chosen:
            note(f"using {len(chosen)} segment(s) matching {pat!r} of {', '.join(runs)}: "
                 f"{describe_labels([s.label for s in chosen])}")
            return Selection(segments=segments, pattern=pat)
    raise no_segments(runs, patterns, segments)


def run_scale(run: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    """Without ``--scale``, a run directory's own sensor inventory gives the channel's scale factor (as
    the engine's analysis step uses it), so results are in SI and agree with the run's."""

    def handler(args: argparse.Namespace) -> int:
        from rig.run_dir import RunDir

        if getattr(args, "scale", None) is None and getattr(args, "channel", None):
            runs = [RunDir(f) for f in args.files if RunDir(f).has_meta()]
            if runs:
                sensor = runs[0].meta().sensor
                inventory = runs[0].sensors()
                args.scale = inventory.scale_factor(inventory.get(sensor), args.channel)
                note(f"--scale {args.scale:g} from {runs[0].sensors_file} (sensor {sensor})")
        return run(args)

    return handler


# ----------------------------------------------------------------------------------------- options
def parse_taus(text: str) -> Literal["octave", "log"] | list[float]:
    """``octave``, ``log`` or a list of τ in seconds."""
    from analysis.io import AnalysisInputError

    if text in ("octave", "log"):
        return cast(Literal["octave", "log"], text)
    try:
        taus = [float(t) for t in text.split(",") if t.strip()]
    except ValueError as exc:
        raise AnalysisInputError(f"--taus {text!r}: use octave, log or a list of seconds like 1,10,100") from exc
    if not taus or any(t <= 0 for t in taus):
        raise AnalysisInputError(f"--taus {text!r}: τ values must be positive seconds")
    return taus


def parse_floats(text: str, what: str) -> list[float]:
    """Numbers separated by commas (``what`` names the option in the refusal)."""
    from analysis.io import AnalysisInputError

    try:
        return [float(t) for t in text.split(",") if t.strip()]
    except ValueError as exc:
        raise AnalysisInputError(f"{what} {text!r}: expected numbers separated by commas") from exc


def parse_lowpass(text: str) -> float | None:
    """A corner frequency in Hz, or none."""
    return None if text.lower() in ("none", "off", "0") else float(text)


def parse_time(text: str | None) -> float | None:
    """An ISO 8601 time as UNIX seconds."""
    if text is None:
        return None
    import obspy

    from analysis.io import AnalysisInputError

    try:
        return float(obspy.UTCDateTime(text).timestamp)
    except Exception as exc:  # UTCDateTime raises several types
        raise AnalysisInputError(f"{text!r} is not a time (use ISO 8601, e.g. 2017-11-01T08:40:00)") from exc


# ----------------------------------------------------------------------------------------- output
def _clean(obj: Any) -> Any:
    """Replace NaN/inf by None so that the output is valid JSON."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    return obj


def print_json(obj: dict[str, Any]) -> None:
    """The one JSON object of ``--json`` on stdout (NaN and infinities as null)."""
    print(json.dumps(_clean(obj)))
