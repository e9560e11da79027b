"""What every compiled kernel shares: the numba decorators, and scalar vector helpers on tuples.

- :func:`jit`: ``numba.njit`` with the machine code cached on disk when some cache directory is writable.
  numba raises at decoration time when it finds no writable place for its cache (a read-only install and no
  writable home, as in some containers); then the kernels compile at each start instead of failing.
- :data:`inline`: for helpers inlined into the kernels.  Helpers take scalars and tuples only: an array
  passed to a helper costs numba an atomic reference count per call, which in a per-state loop is most of
  the time.
- :class:`Layout`: the one definition of a packed array's fields (a table of names and sizes, in order), from
  which the packers, the kernels and the readers take their offsets.  The kernels import the offsets as
  module-level ints, which numba freezes as compile-time constants: a named offset costs nothing.
- Every kernel uses ``fastmath={"contract"}`` (LLVM may fuse multiply-adds, as gcc -O3 does in C; no other
  fast-math flag, so NaN and infinities keep their meaning), ``error_model="numpy"`` (a division by zero
  gives inf or NaN, as in NumPy, instead of raising) and ``no_cfunc_wrapper=True``: numba otherwise lowers and
  optimizes a second, C-callable entry point beside each function's Python one, which only a ``cfunc`` or a
  ctypes caller uses (none here; a compiled function passed to another as an argument is specialized on, not
  called through it).  It was 6 % of the cutting kernel's cold compile (benchmarks/bench_compile.py).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from dataclasses import dataclass

import numba

OPTIONS = dict(fastmath={"contract"}, error_model="numpy", no_cfunc_wrapper=True)


def jit(borrowing=False, **options):
    """``numba.njit(cache=True, **OPTIONS, **options)`` (``options`` may replace an option of :data:`OPTIONS`),
    or without the cache where none can be written.

    ``borrowing``: the function allocates no array and keeps none, it only reads and writes the arrays it is
    given; then numba's reference counting is left out of it (its private ``_nrt=False`` flag).  Counted, every
    array passed to an inlined helper costs an atomic increment and decrement per call that LLVM cannot remove:
    in the cutting kernel's per-pick helpers that was a fifth of the time.  A function that allocates fails to
    compile with it (the allocation needs the runtime), so the flag cannot hide a leak."""
    merged = {**OPTIONS, **options, **({"_nrt": False} if borrowing else {})}

    def wrap(f):
        try:
            return numba.njit(cache=True, **merged)(f)
        except RuntimeError as exc:
            if "cannot cache" not in str(exc):
                raise
            return numba.njit(cache=False, **merged)(f)
    return wrap


@dataclass(frozen=True, init=False)
class Layout:
    """The fields of a packed array, in order: ``Layout(("origin", 3), ("rotation", 9), ...)``.

    Each field takes ``size`` consecutive slots from its :meth:`offset`; :attr:`size` is the whole.  The
    modules that define a layout unpack :attr:`offsets` into named module-level ints (one per field, in
    table order) for the kernels, so that adding a field moves every later offset with it, and a field
    added to the table without its name fails at import.
    """

    fields: tuple[tuple[str, int], ...]
    size: int

    def __init__(self, *fields: tuple[str, int]):
        names = [name for name, _ in fields]
        if len(set(names)) != len(names) or any(size < 1 for _, size in fields):
            raise ValueError(f"a layout's names are unique and its sizes positive: {fields}")
        object.__setattr__(self, "fields", tuple(fields))
        object.__setattr__(self, "size", sum(size for _, size in fields))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.fields)

    @property
    def offsets(self) -> tuple[int, ...]:
        """Every field's first slot, in table order."""
        return tuple(itertools.accumulate((size for _, size in self.fields[:-1]), initial=0))

    def offset(self, name: str) -> int:
        return self.offsets[self.names.index(name)]

    def slice(self, name: str) -> slice:
        """The slots of field ``name``."""
        k = self.names.index(name)
        return slice(self.offsets[k], self.offsets[k] + self.fields[k][1])

    def __iter__(self) -> Iterator[tuple[str, int]]:
        return iter(self.fields)

    def __len__(self) -> int:
        return len(self.fields)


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
