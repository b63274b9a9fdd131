"""Beyond the paper: each gyro's bias and earth-rate scale factor from several orientations (synthetic)."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.earth_multiposition import (
    Orientation,
    earth_multiposition,
    earth_rate_in_sensor,
    group_positions,
    orientation_of,
)
from analysis.io import AnalysisInputError, Segment
from tests.synth_six import T0, quiet, truth

LAT = 48.1623
# level at four headings, then on the side at 270° (X west, Y down, Z south: −Ω cos φ on Z)
POSITIONS = [(0.0, 0.0), (90.0, 0.0), (180.0, 0.0), (270.0, 0.0), (270.0, -90.0)]
BIAS = np.array([4e-7, -6e-7, 5e-7])  # rad/s, ~0.1 deg/h: 1 % of the vertical earth rate


def _recording(seed: int, positions=POSITIONS, duration_s: float = 1800.0):
    rng = np.random.default_rng(seed)
    sg, _ = truth(rng, gyro_sigma=0.0)
    out = []
    for k, (h, r) in enumerate(positions):
        w = earth_rate_in_sensor(LAT, h, r)
        out.append((Orientation(label=f"earth-mp/s/h{h:.0f}/r{r:.0f}", heading_deg=h, roll_deg=r),
                    quiet(w, sg, BIAS, duration_s, rng, start=T0 + k * 1e4)))
    return sg, out


def test_bias_and_scale_factor_separated_within_u_and_single_position_off_by_the_bias():
    sg, pos = _recording(1)
    res = earth_multiposition(pos, LAT)
    assert set(res.gyros) == {"HJX", "HJY", "HJZ"}
    for i, ch in enumerate(("HJX", "HJY", "HJZ")):
        g = res.gyros[ch]
        s_true = sg[i, i]
        print(f"\n{ch}: S {g.scale_factor:.0f} ± {g.uncertainty.expanded:.0f} (truth {s_true:.0f}); "
              f"bias {g.bias_rad_s:.3e} ± {g.bias_uncertainty.expanded:.1e} (truth {BIAS[i]:.3e}); "
              f"single {g.single_position_scale_factor:.0f}")
        assert abs(g.scale_factor - s_true) <= g.uncertainty.expanded
        assert abs(g.bias_rad_s - BIAS[i]) <= g.bias_uncertainty.expanded
        # the single-orientation estimate is off by S·b/ω, far beyond the multi-position U
        assert abs(g.single_position_scale_factor - s_true) > 3 * g.uncertainty.expanded
        assert g.single_position_error == pytest.approx(g.expected_bias_error, rel=0.1)


def test_turned_only_about_the_vertical_cannot_separate_the_vertical_gyro():
    _, pos = _recording(2, positions=[(0.0, 0.0), (180.0, 0.0)], duration_s=600.0)
    res = earth_multiposition(pos, LAT)
    assert "HJZ" in res.not_separable and "HJZ" not in res.gyros
    assert "HJX" in res.gyros  # X sees +Ω cos φ and −Ω cos φ


def test_one_position_is_refused():
    _, pos = _recording(3, positions=[(0.0, 0.0)], duration_s=600.0)
    with pytest.raises(AnalysisInputError, match="two orientations"):
        earth_multiposition(pos, LAT)


def test_orientation_from_segment_labels():
    segs = [Segment(label="earth-mp/a/h90/r-90", start=20.0, end=30.0),
            Segment(label="earth-mp/a/h0/r0", start=0.0, end=10.0),
            Segment(label="noise/x", start=40.0, end=50.0)]
    groups = group_positions(segs, "earth-mp/*")
    assert [(o.heading_deg, o.roll_deg) for o, _ in groups] == [(0.0, 0.0), (90.0, -90.0)]
    with pytest.raises(AnalysisInputError, match="names no orientation"):
        orientation_of("earth-mp/a/level")


def test_rolled_frame_matches_the_simulated_world():
    from drivers.clock import ManualClock
    from drivers.sim.world import World
    from rig.sim_rig import sensor_truth

    w = World(ManualClock(0.0), sensor_truth("0083"), latitude_deg=LAT)
    for h, r in POSITIONS:
        w.mount.heading_deg, w.mount.roll_deg = h, r
        assert earth_rate_in_sensor(LAT, h, r) == pytest.approx(w.earth_rate_sensor(), abs=1e-15)
