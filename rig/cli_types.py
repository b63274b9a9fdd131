"""Argument types for command-line numbers: a bad value is refused while parsing, before anything is created.

argparse turns an ``ArgumentTypeError`` into ``rig run: error: argument --speed: ...`` and exit 2,
so ``rig run --speed nan`` stops before a run directory or an index row exists.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


def positive_number(text: str) -> float:
    """A finite number above zero (``--speed``, ``--scale``)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number above 0, got {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be a finite number above 0, got {text!r}")
    return value


def speed_factor(text: str) -> float:
    """``--speed``: simulated seconds per real second, at least ``MIN_SPEED`` (slower would be a run
    nobody sees end: ``--speed 1e-300`` was accepted and never finished)."""
    from drivers.virtual_time import MIN_SPEED  # asyncio's modules: only when --speed is given

    value = positive_number(text)
    if value < MIN_SPEED:
        raise argparse.ArgumentTypeError(
            f"must be at least {MIN_SPEED:g} (100 s of real time per simulated second), got {text!r}")
    return value


def seed_number(text: str) -> int:
    """A whole number from 0 (``--seed``: numpy's generators refuse a negative seed)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number from 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be 0 or above, got {text!r}")
    return value


def _channel_of(instrument: str, what: str) -> Callable[[str], str]:
    """A SEED channel code whose instrument letter (the second) is ``instrument``: J for a rotation
    rate sensor, N for an accelerometer (SEED manual, appendix A), so a gyro analysis is not run on an
    accelerometer channel, or the other way round, and reported in the wrong unit."""

    def parse(text: str) -> str:
        code = text.strip().upper()
        if len(code) != 3 or not code.isalnum():
            raise argparse.ArgumentTypeError(f"expected a three-letter SEED channel code, got {text!r}")
        if code[1] != instrument:
            raise argparse.ArgumentTypeError(
                f"{code} is not {what} (its second letter would be {instrument}, as in H{instrument}Z)")
        return code

    parse.__name__ = f"{what.split()[-1]}_channel"
    return parse


gyro_channel = _channel_of("J", "a rotation-rate (gyro) channel")
accelerometer_channel = _channel_of("N", "an accelerometer channel")


__all__ = ["accelerometer_channel", "gyro_channel", "positive_number", "seed_number", "speed_factor"]
