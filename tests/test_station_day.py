"""The station-day metrics on hand-made traces: coverage (gaps, overlaps, the day's edges), hourly
means and their largest step, the quietest hours' mean."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.station_day import Span, coverage, hourly, max_hourly_step, quiet_mean, timing_quality

DAY = 86400.0


def test_a_whole_day_is_available_without_gaps():
    c = coverage([Span(start=0.0, npts=86400, sampling_rate=1.0)], 0.0, DAY)
    assert (c.availability, c.gaps, c.overlaps, c.samples) == (1.0, 0, 0, 86400)


def test_a_gap_inside_the_day_and_one_at_its_end_are_counted_and_timed():
    spans = [Span(start=0.0, npts=3600, sampling_rate=1.0), Span(start=7200.0, npts=72000, sampling_rate=1.0)]
    c = coverage(spans, 0.0, DAY)
    assert c.gaps == 2  # 1 h after the first trace, and the last 2 h of the day
    assert c.gap_seconds == pytest.approx(3600 + 7200)
    assert c.availability == pytest.approx(75600 / DAY)


def test_a_clock_jumping_back_leaves_an_overlap_not_a_gap():
    spans = [Span(start=0.0, npts=43200, sampling_rate=1.0), Span(start=43198.0, npts=43202, sampling_rate=1.0)]
    c = coverage(spans, 0.0, DAY)
    assert (c.overlaps, c.overlap_seconds, c.gaps) == (1, pytest.approx(2.0), 0)
    assert c.availability == 1.0


def test_timing_quality_ignores_records_without_blockette_1001():
    assert timing_quality(np.array([100, -1, 10, 100])) == (70.0, 10.0)
    assert timing_quality(np.array([-1, -1])) == (None, None)


def test_a_bias_step_is_the_largest_step_between_hourly_means():
    rng = np.random.default_rng(3)
    x = rng.normal(0.0, 1.0, 86400)
    x[50000:] += 10.0
    h = hourly([(0.0, x)], 1.0, 0.0)
    assert len(h.hours) == 24
    # hour 13 holds 3200 s before the step and 400 after it: the next hour is 10 × 3200/3600 above it
    assert max_hourly_step(h) == pytest.approx(10.0 * 3200 / 3600, abs=0.2)


def test_the_quiet_mean_takes_the_hours_of_least_short_term_noise():
    rng = np.random.default_rng(4)
    sigma = np.where((np.arange(86400) // 3600) % 24 < 6, 0.1, 5.0)  # quiet from 0 to 6 h
    x = 3.0 + rng.normal(0.0, 1.0, 86400) * sigma
    q = quiet_mean(hourly([(0.0, x)], 1.0, 0.0), 6)
    assert q is not None and q.hours == [0, 1, 2, 3, 4, 5]
    assert q.mean == pytest.approx(3.0, abs=0.01)
    assert q.std_error < 0.01
