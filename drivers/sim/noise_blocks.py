"""The sensor model's slow noise drawn a block at a time: a bank of Gauss-Markov processes and the linear
interpolation of coarse samples to the full rate.

Arrays are channel-major, (channels, samples): numpy's inner loops then run along the samples (with six
channels last, every broadcast of a per-channel constant ran a loop of six, a hundred times slower per
element).
"""

from __future__ import annotations

import numpy as np

#: the largest |ln φ| × steps a scan takes at once: φ^-k stays far from overflowing (e^709)
_SCAN_EXPONENT = 200.0


class GaussMarkovBank:
    """First-order Gauss-Markov processes x[k] = φ x[k-1] + σ_drive w[k], each on the three channels of a
    triad (FOG: channels 0-2, MEMS: 3-5), summed per channel."""

    def __init__(self, phi: list[float], fog: list[bool], drive: np.ndarray, state: np.ndarray) -> None:
        self.phi = np.asarray(phi, dtype=np.float64)  # (P,)
        self.fog = np.asarray(fog, dtype=bool)  # (P,): on the FOG triad, else on the MEMS one
        self.drive = np.asarray(drive, dtype=np.float64).reshape(-1, 3)  # (P, 3) σ of the drive
        self.state = np.asarray(state, dtype=np.float64).reshape(-1, 3)  # (P, 3) the latest values
        self._powers: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def __len__(self) -> int:
        return len(self.phi)

    def total(self) -> np.ndarray:
        """The sum of the processes' latest values per channel, (6,)."""
        out = np.zeros(6)
        out[:3] = self.state[self.fog].sum(axis=0)
        out[3:] = self.state[~self.fog].sum(axis=0)
        return out

    def draw(self, rng: np.random.Generator, m: int) -> np.ndarray:
        """The next ``m`` steps of every process, summed per channel: (6, m). The normals are one draw
        (P, m, 3), the same numbers as one (m, 3) draw per process in turn.

        Each process as a scan, x[k] = φ^k (φ x[-1] + Σ_{j≤k} φ^-j e[j]), all processes at once (a
        recursive filter costs a call per process and block), in pieces short enough for φ^-k to stay
        finite: the same values as the recursion, to rounding."""
        p = len(self.phi)
        e = np.empty((p, 3, m))
        np.multiply(rng.standard_normal((p, m, 3)).transpose(0, 2, 1), self.drive[:, :, None], out=e)
        # the fastest-decaying process (the smallest φ) bounds the piece: its φ^-k grows quickest
        fastest = float(-np.log(np.maximum(self.phi.min(), np.finfo(np.float64).tiny)))
        step = max(1, int(_SCAN_EXPONENT / max(fastest, 1e-300)))
        for lo in range(0, m, step):
            hi = min(m, lo + step)
            up, down = self._scan_powers(hi - lo)
            piece = e[:, :, lo:hi]
            piece *= down[:, None, :]
            np.cumsum(piece, axis=2, out=piece)
            piece += (self.phi[:, None] * self.state)[:, :, None]
            piece *= up[:, None, :]
            self.state = piece[:, :, -1].copy()
        out = np.empty((6, m))
        out[:3] = e[self.fog].sum(axis=0)
        out[3:] = e[~self.fog].sum(axis=0)
        return out

    def _scan_powers(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(φ^j, φ^-j) for j = 0 .. k-1, (P, k), kept per k."""
        got = self._powers.get(k)
        if got is None:
            # a process far shorter than a step has φ = 0 (e^-dt/τ underflows): ln 0 · 0 would be NaN
            ln_phi = np.log(np.maximum(self.phi, np.finfo(np.float64).tiny))
            j = ln_phi[:, None] * np.arange(k, dtype=np.float64)[None, :]
            got = self._powers[k] = (np.exp(j), np.exp(-j))
        return got


def interpolate(last: np.ndarray, coarse: np.ndarray, d: int) -> np.ndarray:
    """Coarse values (c, m), each the value at the end of its step of ``d`` samples, linearly interpolated
    to the full rate from ``last`` (c,), the value before the first step: (c, m·d)."""
    c, m = coarse.shape
    knots = np.empty((c, m + 1))
    knots[:, 0] = last
    knots[:, 1:] = coarse
    frac = (np.arange(d) + 1.0) / d
    out = np.empty((c, m, d))
    np.multiply(np.diff(knots, axis=1)[:, :, None], frac[None, None, :], out=out)
    out += knots[:, :-1, None]
    return out.reshape(c, m * d)
