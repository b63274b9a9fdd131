"""The declaration of one analysis method, and the choice of its default segments."""

from __future__ import annotations

import importlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from analysis.selection import select_segments

if TYPE_CHECKING:
    from pydantic import BaseModel

    from analysis.io import Segment


@dataclass(frozen=True)
class CertificatePart:
    """What a method's results give a certificate."""

    #: its scale factors enter the results table (a run without any such result certifies nothing)
    scale_factor: bool = False
    #: the name the results table gives a method that separates the bias by several orientations
    orientations: str | None = None
    #: noise figures (Allan deviation, PSD, operating range, temperature dependence) per channel
    noise: bool = False
    #: the section of results beyond the reference method (the paper's)
    beyond: bool = False
    #: its recordings are the earth reference: their placements are the orientation the certificate states
    earth_reference: bool = False


@dataclass(frozen=True)
class MethodSpec:
    """One analysis method as every part of the rig sees it."""

    name: str
    #: one line, the ``rig analyze`` help
    help: str
    #: ``module:function`` that runs it in the engine (on a :class:`rig.engine.method_call.MethodCall`)
    runner: str
    #: ``module:Model`` of its result (of one channel's result where ``channel_job`` is set)
    result: str
    #: the segments it reads when the step names none, most preferred first: the first pattern that
    #: matches a segment of the run is used (``{channel}`` is the channel whose segments hold the data)
    patterns: tuple[str, ...]
    #: the channels a step may name (empty: it names none; the method reads what it needs)
    channels: tuple[str, ...] = ()
    #: how a refusal names those channels ("a gyro channel")
    channels_what: str = "a channel"
    #: the channel analysed when the step names none (None: every connected channel, or none)
    default_channel: str | None = None
    #: where a channel's data sits in another channel's segments (HNX is tilted in the HJY tilt runs)
    segment_channel: Mapping[str, str] = field(default_factory=dict)
    #: ``module:Model`` of the step's own parameters (beyond method, channel, channels, segments, name)
    parameters: str = "rig.methods.parameters:NoParameters"
    #: one recording per analysis: recordings of different labels are analysed apart unless pooled
    one_recording: bool = False
    #: ``module:function`` of one channel's analysis, run on the worker processes of the channel pool
    channel_job: str | None = None
    certificate: CertificatePart = CertificatePart()

    def takes_channel(self, channel: str) -> bool:
        """Whether a step may name ``channel``."""
        return channel in self.channels

    def default_patterns(self, channel: str | None = None) -> list[str]:
        """The patterns the method looks for when no segments are named, most preferred first."""
        channel = channel or self.default_channel
        held_by = self.segment_channel.get(channel or "", channel)
        return [p.format(channel=held_by or "*") for p in self.patterns]

    def choose_pattern(self, segments: Sequence[Segment], explicit: str | None, channel: str | None = None) -> str:
        """``explicit``, else the first default pattern that matches one of ``segments``, else the first
        default (whose empty selection the analysis then refuses, naming the run's labels)."""
        if explicit:
            return explicit
        patterns = self.default_patterns(channel)
        return next((p for p in patterns if select_segments(segments, p)), patterns[0])

    def parameter_model(self) -> type[BaseModel]:
        """The pydantic model of the step's own parameters."""
        model: type[BaseModel] = resolve(self.parameters)
        return model

    def result_model(self) -> type[BaseModel]:
        """The pydantic model of the result (of one channel's, for a method run channel by channel)."""
        model: type[BaseModel] = resolve(self.result)
        return model


def resolve(path: str) -> Any:
    """The object a ``module:name`` path names, importing its module."""
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)
