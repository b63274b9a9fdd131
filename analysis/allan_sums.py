"""The sums behind the overlapping and modified Allan deviation (NIST SP1065 eqs. 11 and 14), per τ.

Input is either rate (frequency-like: gyro rate, acceleration) or angle (phase-like: its integral).
Rate is integrated once into phase in *sample units*, x_k = Σ_{i<k}(y_i − ȳ), so the τ0 factors cancel
and the deviation comes out in the rate's own unit. The mean is removed first (as SP1065 and
allantools do) so that the running sum stays small and keeps its digits.

Speed matters: a 5-day 100 Hz record has 43.2 M samples. Each τ is one O(N) pass, done in chunks that
stay in cache, without full-length temporaries (the only large allocation is x itself):

* OADEV: with d_k = x_{k+m} − x_k, a_n = d_n and b_n = d_{n+m}, the second difference is
  v_n = b_n − a_n while a_n + b_n = x_{n+2m} − x_n is d at lag 2m, so
  Σv² = 2(Σa² + Σb²) − Σ(d at lag 2m)². Σa² and Σb² are Σd² less m terms at either end, so every lag
  costs one subtraction and one BLAS dot product per sample, and for octave τ the lag-2m sums are the
  next τ's own. Lags shorter than a chunk advance together over the same chunk of x while it is in
  cache; longer lags go in groups of multiples (M, 2M, 4M, …) that share one memory pass over x. The
  form can lose digits when d ≫ v (strong drift or rate random walk); ρ = 2(Σa² + Σb²)/Σv² measures
  the loss, and the τ whose ρ exceeds ``CANCELLATION_LIMIT`` are recomputed directly from v, all in one
  more pass. For rate input the lag-1 sums come from the integration pass itself.

  Not used: Σd² = Σx_{k+m}² + Σx_k² − 2·x[m:]·x[:-m] (squares from one Σx², the cross term a dot on two
  views, no subtraction). x is a random walk (an integrated one with rate random walk), so Σx² ≫ Σv²:
  on the 4.32 M benchmark record the rigorous bound 1024·ε·(4S_m + S_2m)/Σv², with
  S_m = Σx[m:]² + Σx[:-m]², is ≤ 1e-11 only for the top three τ (4.5e-2 at m = 1), and those long
  lags are memory-bound, where the dot form reads the same two streams (34 vs 44 ms per lag on
  43.2 M), so it would save < 5 %.
* MDEV: the inner sums u_j = Σ_{i=j}^{j+m-1} v_i obey u_{j+1} = u_j + (x_{j+3m} − 3x_{j+2m} + 3x_{j+m} − x_j),
  a running sum of third differences (values of the size of u, so no digits are lost), seeded by u_0.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from scipy.linalg.blas import ddot

from analysis.allan_kernels import DOT, aligned_empty, prefix_sum4, scratch, sumsq

Progress = Callable[[float], None]

CHUNK = 1 << 16  # samples per chunk: a few views of this size stay in L2
# The three-term OADEV sum loses digits in proportion to ρ = (Σa² + Σb²)·2/Σv². Each Σd² is exact up
# to one BLAS dot of ≤ 8192 positive terms (OpenBLAS: ≥ 16 partial sums, worst 512·ε ≈ 6e-14), the
# parts being added by math.fsum, so the result is good to ~1e-13·ρ; above this ρ the τ is redone
# directly (worst case 3e-10 relative, typical 1e-12).
CANCELLATION_LIMIT = 3000.0
# Long lags are summed in groups of multiples M … GROUP_SPAN·M, visiting x in pieces of GROUP_PIECE
# samples: the GROUP_SPAN + 1 pieces alive at a time (1.2 MiB) stay in L2.
GROUP_SPAN = 8
GROUP_PIECE = 1 << 14


LevelSums = tuple[float, float, float]  # Σd², Σ over the first m, Σ over d_{N-2m} … d_{N-m-1}


def rate_to_phase(rate: np.ndarray, chunk: int = 1 << 16) -> np.ndarray:
    """Phase in sample units: x_0 = 0, x_k = Σ_{i<k} (y_i − ȳ), length N + 1."""
    return rate_to_phase_with_lag1(rate, chunk)[0]


def rate_to_phase_with_lag1(rate: np.ndarray, chunk: int = 1 << 16) -> tuple[np.ndarray, LevelSums | None]:
    """Phase, and the lag-1 sums of its differences (which are y − ȳ) while they are in cache.

    Chunked so that only the output is allocated; each chunk continues from the previous one's last
    value. Taking Σ(y − ȳ)² here saves the OADEV a whole pass over x for m = 1.
    """
    y = np.asarray(rate, dtype=np.float64)
    n = len(y)
    x = aligned_empty(n + 1)
    x[0] = 0.0
    if n == 0:
        return x, None
    mean = float(np.mean(y))
    chunk -= chunk % 4
    buf = scratch(min(chunk, n), x)
    block_sums = np.empty(chunk // 4, dtype=np.float64)
    parts: list[float] = []
    carry = 0.0
    for i in range(0, n, chunk):
        c = min(chunk, n - i)
        b = buf[:c]
        np.subtract(y[i : i + c], mean, out=b)
        parts.append(sumsq(b))
        c4 = c - c % 4
        if c4:
            prefix_sum4(b[:c4], x[1 + i : 1 + i + c4], carry, block_sums)
        if c4 < c:  # the last few samples of the record
            b[c4] += float(x[i + c4])
            np.cumsum(b[c4:], out=x[1 + i + c4 : 1 + i + c])
        carry = float(x[i + c])
    first, last = float(y[0]) - mean, float(y[-1]) - mean
    return x, (math.fsum(parts), first * first, last * last)


def _direct_sums(x: np.ndarray, lags: Sequence[int], chunk: int = CHUNK) -> list[float]:
    """Σ (x_{n+2m} − 2x_{n+m} + x_n)² over n = 0 … N−2m−1 for each m, without cancellation.

    Chunk-major like the level sums, so that x is streamed from memory once for all the lags that
    need this exact form (on a 43.2 M record, one pass per lag cost ~45 ms of memory traffic each).
    For m ≤ chunk, d_k = x_{k+m} − x_k is formed once over the chunk plus m and v_n = d_{n+m} − d_n
    taken from two views of it (two subtractions per sample); for longer lags the three views of x
    are combined directly (three).
    """
    n_x = len(x)
    if not lags:
        return []
    dbuf = scratch(2 * chunk, x, 1024)
    vbuf = scratch(chunk, x, 3072)
    parts: list[list[float]] = [[] for _ in lags]
    for i in range(0, n_x - 2 * min(lags), chunk):
        for j, m in enumerate(lags):
            n = n_x - 2 * m
            if i >= n:
                continue
            c = min(chunk, n - i)
            v = vbuf[:c]
            if m <= chunk:
                d = dbuf[: c + m]
                np.subtract(x[i + m : i + 2 * m + c], x[i : i + m + c], out=d)
                np.subtract(d[m : m + c], d[:c], out=v)
            else:
                np.subtract(x[i + 2 * m : i + 2 * m + c], x[i + m : i + m + c], out=v)
                v -= x[i + m : i + m + c]
                v += x[i : i + c]
            parts[j].append(sumsq(v))
    return [math.fsum(p) for p in parts]


def _group_far_lags(lags: Sequence[int]) -> list[list[int]]:
    """Split lags into groups [M, f₂M, f₃M, …] of integer multiples of their smallest, f ≤ GROUP_SPAN.

    Octave lags 2^16 … 2^23 give two groups of four; log-spaced τ at least pair each m with its 2m.
    """
    rest = sorted(set(lags))
    groups: list[list[int]] = []
    while rest:
        base = rest[0]
        group = [m for m in rest if m % base == 0 and m // base <= GROUP_SPAN]
        groups.append(group)
        rest = [m for m in rest if m not in group]
    return groups


class _Sums:
    """Per-lag accumulators of the level sums: partial Σd² (added by math.fsum), head and tail parts."""

    def __init__(self, lags: Sequence[int], n_x: int) -> None:
        self.full: dict[int, list[float]] = {m: [] for m in lags}
        self.head: dict[int, float] = dict.fromkeys(lags, 0.0)
        self.tail: dict[int, float] = dict.fromkeys(lags, 0.0)
        self.n_x = n_x
        self.done = 0
        self.work = float(sum(n_x - m for m in lags)) or 1.0

    def edges(self, d: np.ndarray, k: int, m: int) -> None:
        """Add the parts of d_k … d_{k+len(d)-1} (lag m) that lie in the first m or the tail window."""
        c = len(d)
        if k < m:
            self.head[m] += sumsq(d[: min(c, m - k)])
        tail_start = self.n_x - 2 * m
        if k + c > tail_start:
            self.tail[m] += sumsq(d[max(tail_start - k, 0) :])


def _near_level_sums(x: np.ndarray, lags: list[int], chunk: int, acc: _Sums,
                     progress: Progress | None) -> None:
    """Level sums for lags shorter than a chunk, chunk-major.

    Every lag is advanced over the same chunk of x while that chunk is in cache (x[k0+m …] overlaps
    it and the next one), so x is streamed from memory once for all of them. The loop body is one
    subtraction over a chunk and dot products over its 8k-sample parts; plain Python scalars and
    lists keep the bookkeeping around them cheap.
    """
    n_x = len(x)
    buf = scratch(chunk, x)
    parts = [buf[i : i + DOT] for i in range(0, chunk, DOT)]  # views made once, not per chunk
    sub, dot = np.subtract, ddot
    lengths = [n_x - m for m in lags]
    fulls = [acc.full[m] for m in lags]
    for k0 in range(0, max(lengths), chunk):
        xa = x[k0 : k0 + chunk]
        for j, m in enumerate(lags):
            n_d = lengths[j]
            if k0 + chunk <= n_d:
                c = chunk
                d = buf
                sub(x[k0 + m : k0 + m + chunk], xa, out=d)
                append = fulls[j].append
                for p in parts:
                    append(dot(p, p))
            elif k0 < n_d:
                c = n_d - k0
                d = buf[:c]
                sub(x[k0 + m : k0 + m + c], xa[:c], out=d)
                fulls[j].append(sumsq(d))
            else:
                continue
            if k0 < m or k0 + c > n_d - m:
                acc.edges(d, k0, m)
            acc.done += c
        if progress is not None:
            progress(acc.done / acc.work)


def _far_level_sums(x: np.ndarray, group: list[int], acc: _Sums, progress: Progress | None) -> None:
    """Level sums for a group of long lags M, f₂M, …, in one pass over x.

    In the chunk-major order every lag ≥ a chunk streams its own view x[k0+m …] from memory, which on
    long records (x larger than the cache) made each long lag a full memory pass. Here x is visited
    in pieces p_j = [r0 + jM, r0 + jM + w) for r0 = 0, w, 2w, … < M: lag fM pairs piece j with piece
    j + f, which was loaded f steps ago (at most GROUP_SPAN pieces of ``GROUP_PIECE`` samples, which
    stay in L2). So the whole group costs one memory pass over x, and the lead piece of a step is the
    base of a later one.
    """
    n_x = len(x)
    base = group[0]
    piece = min(GROUP_PIECE, base)
    buf = scratch(piece, x)
    parts = [buf[i : i + DOT] for i in range(0, piece, DOT)]
    sub, dot = np.subtract, ddot
    lengths = [n_x - m for m in group]
    fulls = [acc.full[m] for m in group]
    # d values of each lag within [edge_lo, edge_hi) need no head/tail bookkeeping
    edge_lo = group[-1]
    edge_hi = n_x - 2 * group[-1]
    done = acc.done
    for r0 in range(0, base, piece):
        w = min(piece, base - r0)
        for k in range(r0, lengths[0], base):
            xb = x[k : k + w]
            for j, m in enumerate(group):
                n_d = lengths[j]
                if k >= n_d:
                    break  # the lags are sorted: the longer ones end earlier
                if w == piece and k + w <= n_d:
                    c = w
                    d = buf
                    sub(x[k + m : k + m + c], xb, out=d)
                    append = fulls[j].append
                    for p in parts:
                        append(dot(p, p))
                else:
                    c = min(w, n_d - k)
                    d = buf[:c]
                    sub(x[k + m : k + m + c], xb[:c], out=d)
                    fulls[j].append(sumsq(d))
                if k < edge_lo or k + c > edge_hi:
                    acc.edges(d, k, m)
                done += c
            if progress is not None and k % (64 * base) < base:
                acc.done = done
                progress(done / acc.work)
    acc.done = done


def _level_sums(x: np.ndarray, levels: np.ndarray, chunk: int,
                progress: Progress | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each lag m: Σd², and the parts of it over the first m and over d_{N-2m} … d_{N-m-1}.

    d_k = x_{k+m} − x_k, k = 0 … N−m−1. Lags shorter than a chunk are done chunk-major, longer ones in
    groups of multiples (see ``_far_level_sums``); either way each sum is one subtraction and one dot
    product per sample, the difference is only in memory traffic.
    """
    lags = [int(m) for m in levels]
    acc = _Sums(lags, len(x))
    near = [m for m in lags if m < chunk]
    if near:
        _near_level_sums(x, near, chunk, acc, progress)
    for group in _group_far_lags([m for m in lags if m >= chunk]):
        _far_level_sums(x, group, acc, progress)
    if progress is not None:
        progress(1.0)
    return (np.array([math.fsum(acc.full[m]) for m in lags]), np.array([acc.head[m] for m in lags]),
            np.array([acc.tail[m] for m in lags]))


def oadev_sums(x: np.ndarray, ms: np.ndarray, chunk: int = CHUNK, progress: Progress | None = None,
               lag1: LevelSums | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Σv² and the number of terms N−2m for each m, v = second difference of phase ``x`` at lag m.

    With a_n = d_n and b_n = d_{n+m} (d at lag m), v_n = b_n − a_n and a_n + b_n = x_{n+2m} − x_n is d
    at lag 2m, so Σv² = 2(Σa² + Σb²) − Σ(d at lag 2m)²: one subtraction and one dot product per sample
    and lag, and for octave τ the lag-2m sums are the next τ's own. Where this three-term form would
    lose more than ~1e-10 to cancellation, the τ is recomputed directly. ``lag1``: the m = 1 level
    sums if already known (from the rate → phase pass).
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    ms = np.asarray(ms, dtype=np.int64)
    n_x = len(x)
    counts = n_x - 2 * ms
    if len(ms) == 0:
        return np.zeros(0), counts
    if np.any(counts < 1):
        raise ValueError(f"{n_x} phase points are too few for m up to {int(ms.max())}")
    levels = np.unique(np.concatenate([ms, 2 * ms]))
    if lag1 is not None and levels[0] == 1:
        full, head, tail = _level_sums(x, levels[1:], chunk, progress)
        full, head, tail = (np.concatenate([[v], arr]) for v, arr in zip(lag1, (full, head, tail), strict=True))
    else:
        full, head, tail = _level_sums(x, levels, chunk, progress)
    pos = {int(m): i for i, m in enumerate(levels)}
    sums = np.zeros(len(ms))
    redo: list[int] = []
    for idx, m in enumerate(ms):
        i, i2 = pos[int(m)], pos[2 * int(m)]
        ab = (full[i] - tail[i]) + (full[i] - head[i])  # Σa² + Σb²
        total = 2.0 * ab - full[i2]
        ratio = 2.0 * ab / total if total > 0 else np.inf
        sums[idx] = total
        if ratio > CANCELLATION_LIMIT:
            redo.append(idx)
    if redo:  # all in one pass over x
        sums[redo] = _direct_sums(x, [int(ms[i]) for i in redo], chunk)
    return sums, counts


def mdev_sums(x: np.ndarray, ms: np.ndarray, chunk: int = CHUNK,
              progress: Progress | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Σu² and the number of terms N−3m+1 for each m, u_j = Σ_{i=j}^{j+m-1} v_i (SP1065 eq. 14)."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    ms = np.asarray(ms, dtype=np.int64)
    n_x = len(x)
    counts = n_x - 3 * ms + 1
    if np.any(counts < 1):
        raise ValueError(f"{n_x} phase points are too few for m up to {int(ms.max())}")
    sums = np.zeros(len(ms))
    work = float(np.sum(counts)) or 1.0
    done = 0.0
    buf = scratch(chunk, x)
    tmp = scratch(chunk, x[chunk // 2 :])
    block_sums = np.empty(chunk // 4 + 1, dtype=np.float64)
    for idx, m in enumerate(ms):
        m = int(m)
        u0 = _first_inner_sum(x, m, chunk)
        total = u0 * u0
        carry = u0
        n_w = int(counts[idx]) - 1  # third differences w_0 … w_{n-2} advance u_0 → u_{n-1}
        for i in range(0, n_w, chunk):
            c = min(chunk, n_w - i)
            w, t = buf[:c], tmp[:c]
            np.subtract(x[i + 3 * m : i + 3 * m + c], x[i : i + c], out=w)
            np.subtract(x[i + 2 * m : i + 2 * m + c], x[i + m : i + m + c], out=t)
            t *= 3.0
            w -= t
            c4 = c - c % 4
            if c4:  # running sum in place: u_{i+1} … u_{i+c}
                prefix_sum4(w[:c4], w[:c4], carry, block_sums)
            if c4 < c:
                w[c4] += float(w[c4 - 1]) if c4 else carry
                np.cumsum(w[c4:], out=w[c4:])
            carry = float(w[-1])
            total += sumsq(w)
        sums[idx] = total
        done += counts[idx]
        if progress is not None:
            progress(done / work)
    return sums, counts


def _first_inner_sum(x: np.ndarray, m: int, chunk: int) -> float:
    """u_0 = Σ_{i<m} (x_{i+2m} − 2x_{i+m} + x_i), the seed of the running MDEV inner sum."""
    total = 0.0
    for i in range(0, m, chunk):
        c = min(chunk, m - i)
        v = x[i + 2 * m : i + 2 * m + c] - 2.0 * x[i + m : i + m + c] + x[i : i + c]
        total += float(np.sum(v))
    return total


def adev_sums(x: np.ndarray, ms: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Non-overlapping Allan variance sums (stride m), SP1065 eq. 7: Σv² and the number of terms."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    sums = np.zeros(len(ms))
    counts = np.zeros(len(ms), dtype=np.int64)
    for idx, m in enumerate(np.asarray(ms, dtype=np.int64)):
        z = x[:: int(m)]
        v = z[2:] - 2.0 * z[1:-1] + z[:-2]
        sums[idx] = sumsq(v)
        counts[idx] = len(v)
    return sums, counts
