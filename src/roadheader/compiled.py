"""What every compiled kernel shares: the numba decorators, and scalar vector helpers on tuples.

- :func:`jit`: ``numba.njit`` with the machine code cached on disk when some cache directory is writable.
  numba raises at decoration time when it finds no writable place for its cache (a read-only install and no
  writable home, as in some containers); then the kernels compile at each start instead of failing.
- :data:`inline`: for helpers inlined into the kernels.  Helpers take scalars and tuples only: an array
  passed to a helper costs numba an atomic reference count per call, which in a per-state loop is most of
  the time.
- Every kernel uses ``fastmath={"contract"}`` (LLVM may fuse multiply-adds, as gcc -O3 does in C; no other
  fast-math flag, so NaN and infinities keep their meaning) and ``error_model="numpy"`` (a division by zero
  gives inf or NaN, as in NumPy, instead of raising).
"""

from __future__ import annotations

import math

import numba

OPTIONS = dict(fastmath={"contract"}, error_model="numpy")


def jit(**options):
    """``numba.njit(cache=True, **OPTIONS, **options)``, or without the cache where none can be written."""
    def wrap(f):
        try:
            return numba.njit(cache=True, **OPTIONS, **options)(f)
        except RuntimeError as exc:
            if "cannot cache" not in str(exc):
                raise
            return numba.njit(cache=False, **OPTIONS, **options)(f)
    return wrap


inline = numba.njit(inline="always", **OPTIONS)


@inline
def half_open(angle):
    """atan2's [-pi, pi] made (-pi, pi], as wrap_angle reports angles."""
    return angle + 2 * math.pi if angle <= -math.pi else angle


@inline
def cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@inline
def rot(R, x0, x1, x2):
    """R (9-tuple, row-major) times x."""
    return (R[0] * x0 + R[1] * x1 + R[2] * x2, R[3] * x0 + R[4] * x1 + R[5] * x2,
            R[6] * x0 + R[7] * x1 + R[8] * x2)


@inline
def rot_t(R, x0, x1, x2):
    """R^T (R a 9-tuple, row-major) times x."""
    return (R[0] * x0 + R[3] * x1 + R[6] * x2, R[1] * x0 + R[4] * x1 + R[7] * x2,
            R[2] * x0 + R[5] * x1 + R[8] * x2)


@inline
def rot_z(R, c, s):
    """R Rz(angle) for R a 9-tuple, cos and sin of the angle."""
    return (R[0] * c + R[1] * s, R[1] * c - R[0] * s, R[2],
            R[3] * c + R[4] * s, R[4] * c - R[3] * s, R[5],
            R[6] * c + R[7] * s, R[7] * c - R[6] * s, R[8])
