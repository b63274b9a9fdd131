"""Numeric kernels of the Allan sums: BLAS sums of squares over short pieces, cache-placed scratch
buffers and a four-chain prefix sum. They know nothing of Allan variances; ``analysis.allan_sums``
builds the per-τ sums from them.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.blas import ddot  # BLAS dot like np.dot, with a third of its call overhead

# OpenBLAS runs dot() on several threads above n = 10000, which on a loaded machine costs 10-50× more
# than it saves on these short vectors; every dot product is therefore taken over at most DOT samples.
DOT = 1 << 13


def sumsq(v: np.ndarray) -> float:
    """Σv² by BLAS dot products over pieces of at most ``DOT`` samples."""
    if len(v) <= DOT:
        return float(ddot(v, v))
    total = 0.0
    for i in range(0, len(v), DOT):
        p = v[i : i + DOT]
        total += float(ddot(p, p))
    return total


def scratch(n: int, like: np.ndarray, offset: int = 2048) -> np.ndarray:
    """An n-float64 buffer on a 64-byte boundary, ``offset`` bytes (default half a page) away from
    ``like``'s address modulo 4 KiB.

    Two measured effects, both on the store stream of ``np.subtract(..., out=buf)``:

    * alignment: numpy only guarantees 16-byte alignment, and with an output that is not on a cache
      line every AVX-512 store is split in two; an aligned output makes the subtraction 1.6× faster
      (0.37 → 0.23 ns per sample in L2; misaligned *inputs* cost only ~5 %).
    * 4K aliasing: stores into the buffer and loads from the data stream would otherwise share their
      low 12 address bits chunk after chunk, and the CPU's 4K-aliasing check stalls the loads
      (measured 20-30 % on the inner loop).
    """
    raw = np.empty(n + 1024, dtype=np.float64)
    target = (like.ctypes.data + offset) & ~63
    shift = ((target - raw.ctypes.data) % 4096) // 8
    return raw[shift : shift + n]


def aligned_empty(n: int) -> np.ndarray:
    """An uninitialised n-float64 array starting on a 64-byte (cache line) boundary."""
    raw = np.empty(n + 8, dtype=np.float64)
    shift = (-raw.ctypes.data % 64) // 8
    return raw[shift : shift + n]


def prefix_sum4(b: np.ndarray, out: np.ndarray, carry: float, block_sums: np.ndarray) -> None:
    """out[k] = carry + Σ_{i≤k} b_i, four interleaved chains instead of one.

    np.cumsum is one chain of dependent additions (≈3 ns per sample here). Summing blocks of four
    first, taking the cumulative sum of the block sums and filling in the three inner values with
    vectorised adds is 1.7× faster; the rounding differs from one long chain only at the 1e-16 level
    of the running sum. ``len(b)`` must be a multiple of 4; ``out`` may be ``b`` itself (every step
    writes only the positions it has just read).
    """
    v = b.reshape(-1, 4)
    o = out.reshape(-1, 4)
    s4 = block_sums[: len(v)]
    np.add(v[:, 0], v[:, 1], out=s4)
    s4 += v[:, 2]
    s4 += v[:, 3]
    s4[0] += carry
    np.cumsum(s4, out=o[:, 3])
    o[0, 0] = carry + v[0, 0]
    np.add(o[:-1, 3], v[1:, 0], out=o[1:, 0])
    np.add(o[:, 0], v[:, 1], out=o[:, 1])
    np.add(o[:, 1], v[:, 2], out=o[:, 2])
