"""The simulated IMU50's output: true scale factors, noise and artefacts on top of the world's motion.

``SensorModel.generate(n)`` returns the next ``n`` samples as raw counts plus the temperature block.
Sample ``k`` covers the interval ``[t0 + k/fs, t0 + (k+1)/fs)``; the simulator stamps it with the end
of that interval (the instant it could be sent).

Exactness where calibration needs it:
* FOG sample = SF × (mean rate over the interval), the mean rate being Δθ/Δt from the tilt at the
  interval edges, so the integrated counts equal SF × Δθ.
* Accelerometer sample = SF × (mean specific force): gravity in the sensor frame plus the vertical
  acceleration as a second difference of the table height, so double integration gives SF × Δz.
* Quantisation to counts carries its rounding residual to the next sample (as the instrument's
  integrating output does), so sums of counts never drift from the exact sums by more than ½ count.

Noise (IEEE-952 terms, values from the paper where it gives them, sections 3.2 and 3.3):
white rate/acceleration noise, bias instability (a bank of Gauss-Markov processes, one per decade of
correlation time, which together give a flat Allan deviation), rate random walk, the FOGs' 0.95 Hz
"ramp-peak" comb, and white noise that grows with temperature on the FOGs and shrinks on the MEMS.
"""

from __future__ import annotations

import math
import zlib

import numpy as np

from drivers.base import CHANNELS
from drivers.sim.comb import COMB_TABLE, comb_rows, comb_table
from drivers.sim.noise_blocks import GaussMarkovBank, interpolate
from drivers.sim.noise_params import DEG, GM_SIGMA_PER_B, UG, NoiseParams
from drivers.sim.world import SensorTruth, World

#: white normals, bias instability + random walk, temperature-readout noise, and the comb (rad/s) at
#: the rotation-driven phase it had when drawn; channel-major, (channels, samples)
_NoiseBlock = tuple[np.ndarray, np.ndarray, "np.ndarray | None", "np.ndarray | None"]


def _unit_seed(seed: int, serial: str) -> list[int]:
    return [seed, zlib.crc32(serial.encode())]


class SensorModel:
    """Generates an IMU50's sample stream, with state carried across calls."""

    #: Gauss-Markov correlation times (s) for the bias-instability banks
    FOG_GM_TIMES = (30.0, 300.0, 3000.0, 30000.0)
    ACCEL_GM_TIMES = (1.0, 10.0, 100.0, 1000.0, 10000.0)
    ACCEL_LF_TIMES = (300.0, 3000.0, 30000.0)

    def __init__(
        self,
        truth: SensorTruth,
        world: World,
        sample_rate: float = 100.0,
        seed: int = 0,
        *,
        params: NoiseParams | None = None,
        t0: float | None = None,
        constants_seed: int | None = None,
    ) -> None:
        if not sample_rate > 0:
            raise ValueError(f"sample_rate must be > 0, got {sample_rate!r}")
        self.truth = truth
        self.world = world
        self.fs = float(sample_rate)
        # the unit's own noisier channels (from its truth) unless the caller sets the noise itself
        self.params = params if params is not None else NoiseParams(channel_noise_scale=dict(truth.noise_scale))
        self.t0 = world.clock.now() if t0 is None else float(t0)
        self.samples = 0  # index of the next sample
        p = self.params
        self._sf = np.array([truth.scale_factors[ch] for ch in CHANNELS], dtype=np.float64)
        self._alive = np.array([truth.connected.get(ch, True) for ch in CHANNELS], dtype=bool)
        self._noise_scale = np.array([p.channel_noise_scale.get(ch, 1.0) for ch in CHANNELS])

        # Per-unit constants come from their own generator, seeded by the run's seed (``constants_seed``:
        # a resumed run has the same unit), so that changing noise settings does not reshuffle them.
        unit = np.random.default_rng(_unit_seed(seed if constants_seed is None else constants_seed, truth.serial))
        lim = truth.limits
        biased = (p.fog_bias_deg_h > 0, p.accel_bias_ug > 0)  # a quiet model has none of these constants
        self._bias = self._constants(
            unit, truth.bias, ("gyro_bias", "accelerometer_bias"),
            (p.fog_bias_deg_h * DEG / 3600.0, p.accel_bias_ug * UG), biased)
        # the paper sees the comb strongest on one axis or another, so its strength varies by axis
        self._comb_amp = p.comb_amplitude_rad_s * unit.uniform(0.5, 2.0, 3)
        self._comb_freq = p.comb_freq_hz * (1.0 + unit.uniform(-0.01, 0.01, 3))
        nh = max(1, min(p.comb_harmonics, int((self.fs / 2.0) / (p.comb_freq_hz * 1.02)) - 1))
        self._comb_h = np.arange(1, nh + 1, dtype=np.float64)
        self._comb_psi = unit.uniform(0.0, 2.0 * math.pi, (3, nh))
        self._comb_phase0 = unit.uniform(0.0, 1.0, 3)  # cycles at sample 0
        # Misalignment: sensing axis i responds to (I + M)[i] · input; M has a zero diagonal (the scale
        # factor is apart). Within the data sheet's limits where it gives them.
        off = ~np.eye(3, dtype=bool)
        self._mis = np.zeros((2, 3, 3))
        for k, (name, sigma) in enumerate((("gyro_misalignment", p.gyro_misalignment_rad),
                                           ("accelerometer_misalignment", p.accel_misalignment_rad))):
            if name in lim and sigma > 0:
                self._mis[k][off] = unit.uniform(-lim[name], lim[name], 6)
            else:
                self._mis[k][off] = unit.normal(0.0, sigma, 6)
        self._cross = bool((self._mis != 0.0).any())
        # bias drift (per second since power-up) and the scale factor's temperature coefficient (per K)
        self._drift = self._constants(unit, truth.bias_drift, ("gyro_bias_drift", "accelerometer_bias_drift"),
                                      (0.0, 0.0), biased)
        self._sf_tempco = self._constants(unit, truth.tempco, ("gyro_tempco", "accelerometer_tempco"), (0.0, 0.0),
                                          biased)
        # harmonic h: amplitude / h**1.5 and its own phase, as one complex coefficient per (axis, h)
        self._comb_coef = (self._comb_amp[:, None] / self._comb_h[None, :] ** 1.5) * np.exp(1j * self._comb_psi)
        self._tempco = np.array(
            [p.fog_bias_tempco_deg_h_per_k * DEG / 3600.0] * 3 + [p.accel_bias_tempco_ug_per_k * UG] * 3
        )
        self._temp_offsets = np.asarray(p.temperature_offsets_c, dtype=np.float64)
        self._comb_rot = np.zeros(3)  # extra cycles driven by rotation so far
        self._comb_tab: tuple[np.ndarray, np.ndarray] | None = None

        self._rng = np.random.default_rng([*_unit_seed(seed, truth.serial), 1])
        gm = self._make_gm_bank()
        self._bank = GaussMarkovBank([phi for phi, _, _ in gm], [bool(drive[0] > 0) for _, drive, _ in gm],
                                     np.array([drive[drive > 0] for _, drive, _ in gm]),
                                     np.array([state[drive > 0] for _, drive, state in gm]))
        self._rrw = np.zeros(6)
        self._rrw_sigma = np.concatenate(
            [
                np.full(3, p.fog_rrw_deg_h_sqrt_h / 60.0 * DEG / 3600.0),  # rad/s per √s
                np.full(3, p.accel_rrw_ug_sqrt_s * UG),  # m/s² per √s
            ]
        ) / math.sqrt(self.fs)
        self._residual = np.zeros(6)  # quantisation carry, counts
        self._dead = np.flatnonzero(~self._alive)
        self._drifting = bool(self._drift.any())
        self._ramps: dict[tuple[int, float], np.ndarray] = {}
        self._steady_key: tuple[object, ...] | None = None
        self._steady_value = np.zeros(6)
        # slow noise at the end of the last drawn block (the bank starts stationary, the walk at 0)
        self._coarse_last = self._bank.total()
        self._buf: _NoiseBlock | None = None  # drawn noise not yet handed out starts at _pos
        self._pos = 0
        self._drawn = 0  # noise samples drawn so far

    # ------------------------------------------------------------------ set-up
    def _constants(self, rng: np.random.Generator, stated: dict[str, float], limits: tuple[str, str],
                   sigmas: tuple[float, float], enabled: tuple[bool, bool] = (True, True)) -> np.ndarray:
        """One constant per channel (gyros, then accelerometers): as the inventory states it, else drawn
        uniformly within the data sheet's limit, else normal with the model's σ; zero for a triad not
        ``enabled`` (a quiet model). All six are drawn whatever is stated, so that a stated value does
        not reshuffle the others."""
        out = np.zeros(6)
        lim = self.truth.limits
        for k, (name, sigma) in enumerate(zip(limits, sigmas, strict=True)):
            sl = slice(3 * k, 3 * k + 3)
            if name in lim:
                out[sl] = rng.uniform(-lim[name], lim[name], 3)
            elif sigma > 0:
                out[sl] = rng.normal(0.0, sigma, 3)
        for i, ch in enumerate(CHANNELS):
            if ch in stated:
                out[i] = stated[ch]
            if not enabled[i // 3]:
                out[i] = 0.0
        return out

    def _make_gm_bank(self) -> list[tuple[float, np.ndarray, np.ndarray]]:
        """(φ, per-channel drive σ, state) per Gauss-Markov process; states start stationary."""
        p = self.params
        fog_q = p.fog_bias_instability_deg_h * DEG / 3600.0 * GM_SIGMA_PER_B
        acc_q = p.accel_bias_instability_ug * UG * GM_SIGMA_PER_B
        # the slow MEMS processes share its σ equally, so their sum has the stated σ
        lf_q = p.accel_low_frequency_ug * UG / math.sqrt(len(self.ACCEL_LF_TIMES))
        bank: list[tuple[float, np.ndarray, np.ndarray]] = []
        for times, q, sl in (
            (self.FOG_GM_TIMES, fog_q, slice(0, 3)),
            (self.ACCEL_GM_TIMES, acc_q, slice(3, 6)),
            (self.ACCEL_LF_TIMES, lf_q, slice(3, 6)),
        ):
            if q == 0.0:
                continue
            for tau in times:
                phi = math.exp(-self.COLOURED_DECIMATION / (self.fs * tau))  # per coarse step
                drive = np.zeros(6)
                drive[sl] = q * math.sqrt(1.0 - phi * phi)
                state = np.zeros(6)
                state[sl] = self._rng.normal(0.0, q, 3)
                bank.append((phi, drive, state))
        return bank

    def white_sigma(self, temperature_c: float) -> np.ndarray:
        """Per-sample white-noise σ (rad/s for HJ*, m/s² for HN*) at a sensor temperature."""
        p = self.params
        dt = temperature_c - p.reference_temp_c
        fog = p.fog_arw_rad_sqrt_s * math.sqrt(self.fs) * max(0.0, 1.0 + p.fog_noise_tempco_per_k * dt)
        acc = p.accel_asd_m_s2 * math.sqrt(self.fs / 2.0) * max(0.0, 1.0 + p.accel_noise_tempco_per_k * dt)
        return np.array([fog] * 3 + [acc] * 3) * self._noise_scale

    @property
    def misalignment(self) -> tuple[np.ndarray, np.ndarray]:
        """The unit's misalignment matrices (gyro, accelerometer): m_ij, rad, zero diagonal."""
        return self._mis[0].copy(), self._mis[1].copy()

    def sensitivity_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """True sensitivity matrices S = diag(SF)·(I + M) (counts per rad/s, counts per m/s²)."""
        eye = np.eye(3)
        return (self._sf[:3, None] * (eye + self._mis[0]), self._sf[3:, None] * (eye + self._mis[1]))

    def _misalign(self, phys: np.ndarray) -> np.ndarray:
        """Apply (I + M) per triad to physical inputs of shape (n, 6): a 3×3 product, cheap."""
        if not self._cross:
            return phys
        out = phys.copy()
        out[:, :3] += phys[:, :3] @ self._mis[0].T
        out[:, 3:] += phys[:, 3:] @ self._mis[1].T
        return out

    @property
    def bias(self) -> np.ndarray:
        """The unit's turn-on biases (rad/s ×3, m/s² ×3), without temperature effects and drift."""
        return self._bias.copy()

    @property
    def bias_drift(self) -> np.ndarray:
        """The unit's bias drift rates (rad/s and m/s² per second since power-up)."""
        return self._drift.copy()

    def bias_at(self, t: float) -> np.ndarray:
        """The unit's bias at clock time ``t`` (turn-on value plus drift; no noise, no temperature)."""
        return self._bias + self._drift * (t - self.t0)

    @property
    def scale_factor_tempco(self) -> np.ndarray:
        """Relative change of each channel's scale factor per kelvin of the sensor's temperature."""
        return self._sf_tempco.copy()

    def sample_edges(self, k0: int, n: int) -> np.ndarray:
        """Clock times of the edges of samples k0 .. k0+n (n+1 values)."""
        return self.t0 + (k0 + np.arange(n + 1, dtype=np.float64)) / self.fs

    # ------------------------------------------------------------------ generation
    #: samples of world-independent noise drawn at a time: big enough that drawing costs per
    #: sample, not per call (a simulated day is 86,400 one-second bursts), and the same draws
    #: whatever sizes the calls come in
    NOISE_BLOCK = 16000
    #: the slow noise processes are drawn at fs / this and interpolated
    COLOURED_DECIMATION = 10

    def _draw_block(self) -> _NoiseBlock:
        """One block of everything that does not depend on the world: the standard normals of the
        white noise, the bias-instability and random-walk sums and the temperature-readout noise.

        The slow processes (Gauss-Markov times of 1 s and more, the random walk) are drawn at
        ``fs / COLOURED_DECIMATION`` and interpolated linearly: above that rate their power is far
        below the white noise, and drawing them at the full rate cost three quarters of a simulated
        day's generation time."""
        b, d = self.NOISE_BLOCK, self.COLOURED_DECIMATION
        m = b // d
        white = self._rng.standard_normal((b, 6)).T.copy()
        coarse = self._bank.draw(self._rng, m) if len(self._bank) else np.zeros((6, m))
        if np.any(self._rrw_sigma > 0):
            steps = self._rng.standard_normal((m, 6)).T * (self._rrw_sigma * math.sqrt(d))[:, None]
            walk = np.cumsum(steps, axis=1)
            coarse += walk
            coarse += self._rrw[:, None]
            self._rrw = self._rrw + walk[:, -1]
        colored = interpolate(self._coarse_last, coarse, d)
        self._coarse_last = coarse[:, -1].copy()
        p = self.params
        tnoise = self._rng.normal(0.0, p.temperature_noise_c, (b, 3)).T.copy() if p.temperature_noise_c > 0 else None
        comb = self._comb_rows(self._drawn, b, self._comb_rot) if np.any(self._comb_amp > 0) else None
        self._drawn += b
        return white, colored, tnoise, comb

    #: points per cycle of the comb's tabulated waveform (:data:`drivers.sim.comb.COMB_TABLE`)
    COMB_TABLE = COMB_TABLE

    def _comb_table(self) -> tuple[np.ndarray, np.ndarray]:
        """One cycle of each axis' comb and its steps (:func:`drivers.sim.comb.comb_table`), made once."""
        if self._comb_tab is None:
            self._comb_tab = comb_table(self._comb_h, self._comb_coef, self.COMB_TABLE)
        return self._comb_tab

    def _comb_wave(self, k0: int, n: int, rot: np.ndarray) -> np.ndarray:
        """The FOG comb (rad/s, (n, 3)) of samples k0 .. k0+n at rotation-driven phase ``rot`` (cycles;
        (3,) or per sample (n, 3)): Σ_h a_h sin(h x + ψ_h), x = 2π φ, read from one tabulated cycle
        per axis (the sum itself costs 12 harmonics × 3 axes per sample; a simulated day has 8.6 M)."""
        return self._comb_rows(k0, n, rot if rot.ndim == 1 else rot.T).T

    def _comb_rows(self, k0: int, n: int, rot: np.ndarray) -> np.ndarray:
        """:meth:`_comb_wave` channel-major: (3, n), ``rot`` (3,) or (3, n)."""
        tab, slope = self._comb_table()
        return comb_rows(tab, slope, self._comb_freq / self.fs, self._comb_phase0, k0, n, rot, self.COMB_TABLE)

    def _noise(self, n: int) -> _NoiseBlock:
        """The next ``n`` samples of world-independent noise (views into the drawn block, or, for a
        request that runs past the block's end, the rest of it joined to the head of the next)."""
        if self._buf is None:
            self._buf, self._pos = self._draw_block(), 0
        rest = self._buf[0].shape[1] - self._pos
        if rest >= n:
            lo, hi = self._pos, self._pos + n
            self._pos = hi
            return tuple(None if a is None else a[:, lo:hi] for a in self._buf)  # type: ignore[return-value]
        parts: list[tuple[np.ndarray | None, ...]] = [tuple(None if a is None else a[:, self._pos:]
                                                            for a in self._buf)]
        need = n - rest
        while True:
            self._buf, self._pos = self._draw_block(), 0
            take = min(need, self._buf[0].shape[1])
            parts.append(tuple(None if a is None else a[:, :take] for a in self._buf))
            self._pos, need = take, need - take
            if need == 0:
                break
        return tuple(None if part[0] is None else np.concatenate(part, axis=1)  # type: ignore[return-value]
                     for part in zip(*parts, strict=True))

    def generate(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The next ``n`` samples: counts int32 (n, 6) HJX..HNZ and temperatures float32 (n, 3)."""
        if n <= 0:
            return np.zeros((0, 6), np.int32), np.zeros((0, 3), np.float32)
        w = self.world
        p = self.params
        fs = self.fs
        k0 = self.samples
        t_a, t_b = self.t0 + k0 / fs, self.t0 + (k0 + n) / fs
        white, colored, tnoise, comb = self._noise(n)  # channel-major, (channels, n)

        # Temperature: the thermal model is slow (minutes), so two evaluations per call suffice.
        temp_a = w.sensor_c(t_a)
        temp_b = w.sensor_c(t_b)
        temp = temp_a + (temp_b - temp_a) * self._ramp(n, n)
        warm = temp - p.reference_temp_c

        # Rotation: mean rate over each interval from the tilt at its edges; gravity as the mean of
        # its edge values; the vertical acceleration as a second difference of the height at the
        # interval midpoints, so that ΣΣ a·dt² telescopes to Δz. A table at rest (most of the time)
        # needs none of it per sample. The sum is built channel-major, (6, n).
        rotating = w.table_moving(t_a - 1.0 / fs, t_b + 1.0 / fs)
        if rotating:
            axis = w.tilt_axis_vector()
            edges = self.sample_edges(k0, n)
            theta = w.tilt_rad(edges)
            dtheta = np.diff(theta)
            phys = np.empty((n, 6))
            # the IMU's oscillator: a sample integrates over 1/(fs·time_base) of true time, so what the
            # motion adds to it (not a constant rate) is time_base times larger, per integration
            tb = w.time_base
            phys[:, :3] = w.earth_rate_sensor()[None, :] + (dtheta * fs * tb)[:, None] * axis[None, :]
            g_edges = w.gravity_sensor(theta)
            phys[:, 3:] = 0.5 * (g_edges[:-1] + g_edges[1:])
            mids = self.t0 + (k0 - 0.5 + np.arange(n + 2, dtype=np.float64)) / fs
            z = w.vertical_displacement_m(mids)
            if np.any(z != z[0]):
                phys[:, 3 + w.vertical_axis_index()] += (z[2:] - 2.0 * z[1:-1] + z[:-2]) * (fs * tb) ** 2
            x = np.ascontiguousarray(self._misalign(phys).T)
            x += self._bias[:, None]
            x += self._tempco[:, None] * warm[None, :]
        else:
            dtheta = None
            # the bias's temperature term first, then the steady input (the sum is the same either way round)
            x = np.multiply.outer(self._tempco, warm)
            x += self._steady(float(w.tilt_rad(np.array([t_a]))[0]))[:, None]

        # The bias's drift since power-up.
        if self._drifting:
            since = t_a - self.t0 + self._ramp(n, fs)
            x += self._drift[:, None] * since[None, :]

        # White noise, scaled with the mean temperature of the batch; bias instability and random walk.
        x += white * self.white_sigma(float(temp.mean()))[:, None]
        x += colored

        # FOG ramp-peak comb: a periodic, non-sinusoidal term whose phase runs at ~0.95 Hz and also
        # advances with the input rotation; it integrates to (almost) nothing, as the paper says.
        # The noise block holds the comb at the rotation phase of when it was drawn; a rotation moves
        # the phase on: this call's comb follows it sample by sample, and what is left of the block is
        # drawn again at the new phase (once per table move).
        if comb is not None:
            if dtheta is not None:
                inc = dtheta[:, None] * axis[None, :] / p.comb_rad_per_cycle
                rot = self._comb_rot[None, :] + np.cumsum(inc, axis=0) - 0.5 * inc
                self._comb_rot = (self._comb_rot + inc.sum(axis=0)) % 1.0
                x[:3] += self._comb_rows(k0, n, rot.T)
                assert self._buf is not None and self._buf[3] is not None
                rest = self._buf[3].shape[1] - self._pos
                if rest:
                    self._buf[3][:, self._pos:] = self._comb_rows(k0 + n, rest, self._comb_rot)
            else:
                x[:3] += comb

        x *= self._sf[:, None]
        if self._sf_tempco.any():  # the scale factor itself changes with the sensor's temperature
            x *= 1.0 + self._sf_tempco[:, None] * warm[None, :]
        counts = self._quantise(x)
        if self._dead.size:
            counts[:, self._dead] = 0

        temps = self._temp_offsets[:, None] + temp[None, :]
        if tnoise is not None:
            temps += tnoise
        self.samples += n
        return counts, np.ascontiguousarray(temps.T, dtype=np.float32)

    def _quantise(self, exact: np.ndarray) -> np.ndarray:
        """Round to counts, carrying the residual so cumulative sums stay within ½ count: ``exact`` is
        (6, n), channel-major, and overwritten; the counts come back (n, 6)."""
        total = np.cumsum(exact, axis=1, out=exact)
        total += self._residual[:, None]
        q = np.rint(total)
        self._residual = total[:, -1] - q[:, -1]
        counts = total  # the sums are no longer needed: the differences of q go in their place
        counts[:, 0] = q[:, 0]
        np.subtract(q[:, 1:], q[:, :-1], out=counts[:, 1:])
        np.clip(counts, -(2**31), 2**31 - 1, out=counts)
        return np.ascontiguousarray(counts.T, dtype=np.int32)

    def _ramp(self, n: int, div: float) -> np.ndarray:
        """(arange(n) + 0.5) / div, kept for the call sizes seen (the simulator's bursts repeat one size)."""
        key = (n, div)
        r = self._ramps.get(key)
        if r is None:
            if len(self._ramps) > 16:
                self._ramps.clear()
            r = self._ramps[key] = (np.arange(n) + 0.5) / div
        return r

    def _steady(self, theta0: float) -> np.ndarray:
        """Input of a sensor at rest tilted by ``theta0`` (earth rate and gravity, misaligned, plus the
        turn-on bias), kept while the tilt and the mount stay as they are."""
        w = self.world
        key = (theta0, tuple(vars(w.mount).values()), w.latitude_deg, w.heading_offset_deg, w.gravity)
        if key != self._steady_key:
            gravity = w.gravity_sensor(np.array([theta0]))[0]
            steady = self._misalign(np.concatenate([w.earth_rate_sensor(), gravity])[None, :])[0]
            self._steady_value = steady + self._bias
            self._steady_key = key
        return self._steady_value


__all__ = ["DEG", "UG", "NoiseParams", "SensorModel"]
