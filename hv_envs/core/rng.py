"""Counter-based random numbers (Philox4x64-10) for the batched core.

Every random number of an episode is a pure function of ``(key, counter)``: the row's
episode key (drawn once per reset from the env's ``np_random``), the fault slot, the purpose
and the step. Nothing is advanced, so a draw cannot shift another one: the same row gives the
same noise whether it runs alone, in a batch, or next to rows that reset (the bug that a shared
sequential stream had). Philox4x64-10 is the generator of Salmon et al., "Parallel random
numbers: as easy as 1, 2, 3" (SC 2011), the same one as :class:`numpy.random.Philox`; the test
suite checks this implementation against numpy's bit for bit.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np

from hv_envs.models.kernels import njit

__all__ = ["Purpose", "normal", "philox4x64", "uniform"]

_M0 = np.uint64(0xD2E7470EE14C6C93)
_M1 = np.uint64(0xCA5A826395121157)
_W0 = np.uint64(0x9E3779B97F4A7C15)
_W1 = np.uint64(0xBB67AE8584CAA73B)
_LOW32 = np.uint64(0xFFFFFFFF)
_S32 = np.uint64(32)
_S11 = np.uint64(11)


class Purpose(IntEnum):
    """Third counter word: what a draw is for (independent streams per purpose)."""

    MAGNITUDE = 0
    ONSET = 1
    NOISE = 2
    WALK = 3


@njit(cache=True, inline="always")
def _mulhilo(a, b):
    """High and low 64-bit words of the 128-bit product ``a * b`` (uint64 arithmetic only)."""
    a_lo, a_hi = a & _LOW32, a >> _S32
    b_lo, b_hi = b & _LOW32, b >> _S32
    lo_lo = a_lo * b_lo
    hi_lo = a_hi * b_lo
    lo_hi = a_lo * b_hi
    hi_hi = a_hi * b_hi
    cross = (lo_lo >> _S32) + (hi_lo & _LOW32) + lo_hi
    hi = hi_hi + (hi_lo >> _S32) + (cross >> _S32)
    return hi, a * b


@njit(cache=True)
def philox4x64(c0, c1, c2, c3, k0, k1):
    """The four 64-bit outputs of Philox4x64-10 for counter ``(c0..c3)`` and key ``(k0, k1)``."""
    for _ in range(10):
        hi0, lo0 = _mulhilo(_M0, c0)
        hi1, lo1 = _mulhilo(_M1, c2)
        c0, c1, c2, c3 = hi1 ^ c1 ^ k0, lo1, hi0 ^ c3 ^ k1, lo0
        k0 = k0 + _W0
        k1 = k1 + _W1
    return c0, c1, c2, c3


@njit(cache=True, inline="always")
def _unit(word):
    """A uint64 as a double in [0, 1): its top 53 bits."""
    return np.float64(word >> _S11) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def uniform(key, slot, purpose, step):
    """A uniform draw in [0, 1) for ``(key, slot, purpose, step)``; all integers >= 0."""
    w0, _, _, _ = philox4x64(np.uint64(step), np.uint64(slot), np.uint64(purpose), np.uint64(0), np.uint64(key),
                             np.uint64(0))  # fmt: skip
    return _unit(w0)


@njit(cache=True)
def normal(key, slot, purpose, step):
    """A standard normal draw for ``(key, slot, purpose, step)`` (Box–Muller on two outputs)."""
    w0, w1, _, _ = philox4x64(np.uint64(step), np.uint64(slot), np.uint64(purpose), np.uint64(0), np.uint64(key),
                              np.uint64(0))  # fmt: skip
    return math.sqrt(-2.0 * math.log(1.0 - _unit(w0))) * math.cos(2.0 * math.pi * _unit(w1))
