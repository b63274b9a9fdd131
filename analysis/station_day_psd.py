"""PSD percentiles of one channel-day with ObsPy's PPSD, in the channel's physical unit.

The caller passes PPSD's metadata arguments (for a certificate's StationXML,
:func:`rig.certificate.stationxml.ppsd_arguments`: a rotation-rate channel needs PPSD's rotation-sensor
handling, else PPSD returns rotational acceleration). The percentiles are averaged in dB over a
frequency band, where the certificate's self-noise is white.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from obspy import Stream
from obspy.signal import PPSD
from pydantic import BaseModel


class PsdPercentiles(BaseModel):
    band_hz: tuple[float, float]
    windows: int  # PPSD windows of the day
    p10_db: float  # dB re 1 (unit)²/Hz, mean over the band
    p50_db: float
    p90_db: float


def psd_percentiles(stream: Stream, metadata: dict[str, Any], band_hz: tuple[float, float], *,
                    window_s: float = 3600.0) -> PsdPercentiles | None:
    """The 10th, 50th and 90th percentiles of the day's PPSD over ``band_hz``; None when no window fits."""
    if not len(stream):
        return None
    ppsd = PPSD(stream[0].stats, ppsd_length=window_s, overlap=0.5, db_bins=(-250.0, 0.0, 0.25),
                period_limits=(0.5 / band_hz[1], 2.0 / band_hz[0]), **metadata)
    ppsd.add(stream)
    n = len(ppsd.times_processed)
    if n == 0:
        return None
    out = {}
    for p in (10, 50, 90):
        periods, db = ppsd.get_percentile(percentile=p)
        f = 1.0 / np.asarray(periods)
        inside = (f >= band_hz[0]) & (f <= band_hz[1])
        out[p] = float(np.mean(np.asarray(db)[inside]))
    return PsdPercentiles(band_hz=band_hz, windows=n, p10_db=out[10], p50_db=out[50], p90_db=out[90])
