"""An analysis method that exists only for the tests: the mean level of one channel over its segments.

It is what adding a method takes: this module (its parameter model, result model and runner) and one
registry line, :data:`SPEC` (tests/test_method_registry.py registers it for the length of a test).
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel

from analysis.io import read_channel
from analysis.selection import select_pieces
from drivers.base import CHANNELS
from rig.engine.method_call import MethodCall
from rig.methods.parameters import Parameters
from rig.methods.spec import MethodSpec


class MeanLevelParameters(Parameters):
    """What a step may give it: a number added to the mean (a parameter no other method has)."""

    offset: float = 0.0


class MeanLevel(BaseModel):
    """The mean of the selected samples, in counts, plus the offset."""

    method: str = "mean level"
    channel: str
    selection: str
    mean: float
    n_samples: int


def run(call: MethodCall) -> tuple[BaseModel, str]:
    """The mean of ``call.channel`` inside the segments the step (or the default pattern) selects."""
    channel = call.channel or "HNZ"
    pattern = call.pattern
    pieces = select_pieces(read_channel([call.run_dir], channel), call.segments, pattern)
    data = np.concatenate([p.data for p in pieces])
    offset = call.params.offset if isinstance(call.params, MeanLevelParameters) else 0.0
    return MeanLevel(channel=channel, selection=pattern, mean=float(data.mean()) + offset,
                     n_samples=int(data.size)), channel


SPEC = MethodSpec("mean-level", "mean level of one channel over its segments (a test's method)",
                  runner="tests.method_mean_level:run", result="tests.method_mean_level:MeanLevel",
                  patterns=("level/*",), channels=CHANNELS, default_channel="HNZ",
                  parameters="tests.method_mean_level:MeanLevelParameters")
