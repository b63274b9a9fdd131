"""The paper's analysis settings that the command line shows as defaults: plain numbers, in a module
that imports nothing, so that building the ``rig`` parser needs neither numpy nor scipy."""

from __future__ import annotations

#: Welch segments of the self-noise PSD: 2^14 samples at 100 Hz
PAPER_SEGMENT_SECONDS = 163.84
PAPER_OVERLAP = 0.7
PAPER_LOWPASS_HZ = 49.0

#: the temperature dependence: centre frequencies of the linear fits (Hz), and the segments of §2.4's
#: 55-min recordings, 40.95 s (4096 samples at 100 Hz)
PAPER_CENTRES = (0.125, 1.0, 8.0, 45.255)
TEMPERATURE_SEGMENT_SECONDS = 40.96
