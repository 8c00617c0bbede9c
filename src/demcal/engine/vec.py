"""Inline helpers the kernels share: LLVM's square root, the cross product, rows of flat
arrays and the pair tables read flat.

The hot passes index with unsigned integers: numba tests a signed index for < 0 at every
access (to count it from the end), which costs the scalar loops up to half their time and
hides the stride-1 runs from LLVM.
"""

from __future__ import annotations

import numpy as np

from demcal.engine.jit import njit


@njit(inline="always")
def sqrt(x):
    """The square root, as LLVM's intrinsic: ``math.sqrt`` is a call into libm (which may
    set errno) where LLVM cannot prove x >= 0, and a call keeps a loop from being
    vectorised. The same bits: both are correctly rounded."""
    return x ** 0.5


@njit(inline="always")
def cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(inline="always")
def xyz(flat, i):
    """Row i (unsigned) of an (n, 3) array read flat (``reshape(-1)``). numba multiplies a
    2-d index by the row length it reads from the array at run time: a multiply per array
    and index, which LLVM cannot share between arrays (their shapes may differ). Flat, 3 i
    is one multiply, shared: the contact pass needs about 30 % fewer instructions, with the
    same bits."""
    k = np.uint64(3) * i
    return flat[k], flat[k + np.uint64(1)], flat[k + np.uint64(2)]


@njit(inline="always")
def flat_tables(T):
    """The pair tables' parameters read flat (see ``xyz``): entry (a, b) at
    a * types + b. Returns (e_star, g_star, beta, mu_s, mu_r, types)."""
    return (T.e_star.reshape(-1), T.g_star.reshape(-1), T.beta.reshape(-1), T.mu_s.reshape(-1),
            T.mu_r.reshape(-1), np.uint64(T.e_star.shape[1]))

