"""One analysis method run on a run directory: what its runner is given, and running it.

The engine's ``analyze`` step and ``rig analyze`` on a run directory both go through
:func:`run_method`: the step's arguments, the method's own parameters (validated by its parameter
model), the run's segments, its calibration context and the unit's inventory entry.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from pydantic import BaseModel

from rig.calibration_context import CalibrationContext
from rig.config import SensorInventory, SensorSpec
from rig.methods.spec import MethodSpec, resolve
from rig.procedure.plan import AnalyzeArgs
from rig.run_segments import load_segments

if TYPE_CHECKING:
    from analysis.io import Segment


@dataclass(frozen=True)
class MethodCall:
    """Everything a method's runner reads."""

    spec: MethodSpec
    args: AnalyzeArgs
    params: BaseModel  # the step's own parameters, as the method's parameter model
    run_dir: Path
    ctx: CalibrationContext
    segments: list[Segment]
    inventory: SensorInventory
    sensor: SensorSpec

    @property
    def channel(self) -> str | None:
        """The channel the step names, else the method's default (None: the method reads what it needs)."""
        return self.args.channel or self.spec.default_channel

    @property
    def pattern(self) -> str:
        """The step's segments, else the first of the method's default patterns that matches."""
        return self.spec.choose_pattern(self.segments, self.args.segments, self.args.channel)

    def scale_factor(self, channel: str) -> float:
        """The inventory's (nominal) scale factor of ``channel`` of this unit."""
        return self.inventory.scale_factor(self.sensor, channel)


#: a method's runner: its result and the channels it covers, as the journal names them ("HJY", "HJ*")
Runner = Callable[[MethodCall], tuple[BaseModel, str]]


def parameters_of(spec: MethodSpec, args: AnalyzeArgs) -> BaseModel:
    """The step's parameters as the method's model: the step fields the model names, and ``params``.

    The plan holds them validated and in canonical units (a length in m, not '0.662 mm'), so they are
    taken as they are rather than parsed again as procedure text."""
    model = spec.parameter_model()
    given = {k: getattr(args, k) for k in model.model_fields if k in AnalyzeArgs.model_fields}
    given.update((k, v) for k, v in args.params.items() if k in model.model_fields)
    return model.model_construct(**given)


def run_method(spec: MethodSpec, args: AnalyzeArgs, run_dir: Path, ctx: CalibrationContext,
               inventory: SensorInventory, sensor: SensorSpec,
               segments: list[Segment] | None = None) -> tuple[BaseModel, str]:
    """Run ``spec``'s runner on ``run_dir`` (its journal's segments unless ``segments`` are given)."""
    runner: Runner = resolve(spec.runner)
    call = MethodCall(spec=spec, args=args, params=parameters_of(spec, args), run_dir=run_dir, ctx=ctx,
                      segments=load_segments(run_dir) if segments is None else segments,
                      inventory=inventory, sensor=sensor)
    return runner(call)
