"""The simulated IMU50's noise and artefact levels (:class:`NoiseParams`) and the units they are given in.

Defaults follow the paper's IMU50 (sections 3.1-3.3); :mod:`drivers.sim.sensor_model` turns them into a
sample stream.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

DEG = math.pi / 180.0
UG = 9.80665e-6  # one micro-g, m/s²
#: Allan plateau of a bank of Gauss-Markov processes (equal σ, correlation times a decade apart)
#: is ≈ 0.74 σ; with σ_min = 0.664·B (IEEE 952) the per-process σ for bias instability B is:
GM_SIGMA_PER_B = 0.664 / 0.74


@dataclass
class NoiseParams:
    """Noise and artefact levels; defaults follow the paper's IMU50 (sections 3.1-3.3).

    FOG white noise: ARW 0.002 deg/√h (σ per sample = N·√fs). Two numbers of the paper bound it
    independently: the earth-rotation scale factor of 0083 scatters by 0.15 % between 60 s sections
    (Table 3: 311 of 201,460), i.e. N ≤ 0.0015·√60·Ω·sin φ ≈ 6e-7 rad/√s; and the tilt-table scatter
    of 0.17 % (Table 2: 342 of 201,082) with flats of a few seconds needs the same. 0.01 deg/√h would
    make both five times larger. Accelerometer white noise as a one-sided amplitude spectral density
    (µg/√Hz; σ per sample = A·√(fs/2)); 5 µg/√Hz leaves the paper's step-table scatter of ~4 %
    (Table 4, a manual table) to the steps themselves.
    Temperature coefficients are fractions per kelvin of the white noise relative to
    ``reference_temp_c``: FOG +0.25 %/K, MEMS −0.3 %/K (section 3.3's slopes over its amplitudes).
    The FOG bias is kept small (navigation grade; the earth-rate calibration of Table 3 only works
    if it is well below the 14 counts of earth rate), but at 0.1 deg/h (about 1 % of the vertical
    earth rate) it visibly biases a one-orientation earth-rate result; the MEMS bias is a few hundred
    counts. Misalignment (non-orthogonality of the sensing axes, cross-axis sensitivity) is drawn per
    unit: each sensing axis i leans towards axis j by m_ij (σ 0.5 mrad for the FOG triad, 1.5 mrad for
    the MEMS triad, sizes of a factory-assembled triad without compensation).
    """

    fog_arw_deg_sqrt_h: float = 0.002
    fog_bias_deg_h: float = 0.1  # σ of each unit's constant (turn-on) bias per axis without data-sheet limits
    fog_bias_instability_deg_h: float = 0.002  # white noise stays dominant to ~1e4 s (section 3.2.1)
    # small enough that the Allan deviation keeps its τ^-1/2 to ~1e4 s (section 3.2.1; 0.004 bent it at 700 s)
    fog_rrw_deg_h_sqrt_h: float = 0.0005
    fog_bias_tempco_deg_h_per_k: float = 0.001
    fog_noise_tempco_per_k: float = 0.0025
    comb_freq_hz: float = 0.95
    comb_amplitude_rad_s: float = 2e-6  # fundamental (×0.5..2 per axis); harmonic h: / h**1.5
    comb_harmonics: int = 12
    comb_rad_per_cycle: float = 5e-5  # extra ramp cycles driven by input rotation
    accel_noise_ug_sqrt_hz: float = 5.0
    accel_bias_ug: float = 80.0  # σ of each unit's constant bias per axis (~300 counts)
    accel_bias_instability_ug: float = 0.5  # flat only past ~100 s (Figure 6)
    #: slow MEMS noise (Gauss-Markov, correlation times ACCEL_LF_TIMES): Table 5's 60 s sections of
    #: gravity scatter by 17 counts of the scale factor, 41 µg of acceleration, where white noise of
    #: 5 µg/√Hz alone gives 0.5 µg; kept below 1e-3 Hz so the step table's 1 s movements do not see it
    accel_low_frequency_ug: float = 35.0
    accel_rrw_ug_sqrt_s: float = 0.002  # acceleration random walk
    accel_bias_tempco_ug_per_k: float = 5.0
    accel_noise_tempco_per_k: float = -0.003
    reference_temp_c: float = 15.0
    #: board and block temperatures relative to the sensor body (°C): FOG, accelerometer, board
    temperature_offsets_c: tuple[float, float, float] = (0.4, 0.2, 1.5)
    temperature_noise_c: float = 0.005
    #: per-channel multiplier on the white noise (a unit's noisier channel, see ``SensorTruth.noise_scale``)
    channel_noise_scale: dict[str, float] = field(default_factory=dict)
    gyro_misalignment_rad: float = 5e-4  # σ of each off-diagonal m_ij of the FOG triad
    accel_misalignment_rad: float = 1.5e-3  # σ of each off-diagonal m_ij of the MEMS triad

    @classmethod
    def quiet(cls) -> NoiseParams:
        """No noise, no bias, no artefacts: the exact signal, quantised (for scale-factor tests)."""
        return cls(
            fog_arw_deg_sqrt_h=0.0,
            fog_bias_deg_h=0.0,
            fog_bias_instability_deg_h=0.0,
            fog_rrw_deg_h_sqrt_h=0.0,
            fog_bias_tempco_deg_h_per_k=0.0,
            comb_amplitude_rad_s=0.0,
            accel_noise_ug_sqrt_hz=0.0,
            accel_bias_ug=0.0,
            accel_bias_instability_ug=0.0,
            accel_low_frequency_ug=0.0,
            accel_rrw_ug_sqrt_s=0.0,
            accel_bias_tempco_ug_per_k=0.0,
            temperature_noise_c=0.0,
            gyro_misalignment_rad=0.0,
            accel_misalignment_rad=0.0,
        )

    @property
    def fog_arw_rad_sqrt_s(self) -> float:
        """N in rad/√s (deg/√h ÷ 60 = deg/√s)."""
        return self.fog_arw_deg_sqrt_h / 60.0 * DEG

    @property
    def accel_asd_m_s2(self) -> float:
        """One-sided white-noise ASD in m/s²/√Hz."""
        return self.accel_noise_ug_sqrt_hz * UG
