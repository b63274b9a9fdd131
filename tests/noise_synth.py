"""Synthetic rate noise of known IEEE 952 coefficients, for the noise-type and coefficient tests.

Made here, independent of the simulator's generator (drivers/sim/sensor_model.py): a test that used
the simulator's own noise would check the analysis against the simulator's idea of it, not against
the definitions. Every generator takes a seeded ``numpy.random.Generator`` and returns rate samples.

Conventions (one-sided rate PSD S(f)):
* white rate (ARW) N: S = 2N² (IEEE 952's two-sided N²), σ per sample N·√fs, so ADEV(τ) = N/√τ;
* flicker rate (bias instability) B: IEEE 952's two-sided B²/(2π f), one-sided S = B²/(π f), whose
  Allan variance is 2 ln2 · B²/π: the ADEV floor √(2 ln2/π)·B = 0.664·B (Annex C). Made as a bank of
  first-order Gauss-Markov processes, four per decade of correlation time, each with variance B²·Δ/π
  (Δ = ln 10/4, the spacing in ln T): the sum of their Lorentzians 4σ²T/(1 + (2πfT)²) over log-spaced
  T is ∫ 4σ²/Δ · dT/(1+(2πfT)²) = σ²/(Δ·f) = B²/(π f) between 1/(2π T_max) and 1/(2π T_min), with a
  ripple well under 1 %;
* rate random walk K: the cumulative sum of white noise, ADEV = K·√(τ/3);
* white angle noise (quantization) Q: white angle of σ = Q, differentiated, ADEV = √3·Q/τ;
* flicker angle noise: angle with S_θ ∝ 1/f, by shaping the spectrum of white noise, differentiated;
* rate ramp R (random run, α = −3): the double cumulative sum of white noise.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

PER_DECADE = 4


def white_rate(n: int, fs: float, arw: float, rng: np.random.Generator) -> np.ndarray:
    return rng.standard_normal(n) * arw * math.sqrt(fs)


def gauss_markov(n: int, fs: float, t_corr: float, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """One first-order Gauss-Markov process, started in its stationary state."""
    phi = math.exp(-1.0 / (fs * t_corr))
    drive = rng.standard_normal(n) * sigma * math.sqrt(1.0 - phi * phi)
    drive[0] = rng.standard_normal() * sigma
    return signal.lfilter([1.0], [1.0, -phi], drive)


def flicker_rate(n: int, fs: float, bias_instability: float, rng: np.random.Generator,
                 t_min: float = 0.1, t_max: float = 1e7) -> np.ndarray:
    """Flicker rate noise of IEEE 952 bias instability B (one-sided S = B²/(π f) over the bank's band)."""
    delta = math.log(10.0) / PER_DECADE
    times = np.exp(np.arange(math.log(t_min), math.log(t_max) + 1e-9, delta))
    sigma = bias_instability * math.sqrt(delta / math.pi)
    out = np.zeros(n)
    for t in times:
        out += gauss_markov(n, fs, float(t), sigma, rng)
    return out


def rate_random_walk(n: int, fs: float, k: float, rng: np.random.Generator) -> np.ndarray:
    return np.cumsum(rng.standard_normal(n)) * k / math.sqrt(fs)


def white_angle(n: int, fs: float, q: float, rng: np.random.Generator) -> np.ndarray:
    return np.diff(rng.standard_normal(n + 1) * q) * fs


def flicker_angle(n: int, fs: float, level: float, rng: np.random.Generator) -> np.ndarray:
    """Rate whose angle has a 1/f spectrum (σ of the angle ``level``)."""
    m = n + 1
    f = np.fft.rfftfreq(m, 1.0 / fs)
    spec = np.fft.rfft(rng.standard_normal(m))
    spec[1:] /= np.sqrt(f[1:] / f[1])
    spec[0] = 0.0
    theta = np.fft.irfft(spec, m)
    return np.diff(theta / theta.std() * level) * fs


def random_run(n: int, fs: float, r: float, rng: np.random.Generator) -> np.ndarray:
    """Rate ramp noise (α = −3): ADEV ∝ τ, about R·τ/√2 at the scale of R."""
    return np.cumsum(np.cumsum(rng.standard_normal(n))) * r / fs**1.5
