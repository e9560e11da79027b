"""Argument checks at the boundary of every public function: one typed :class:`~roadheader.errors.InputError`
naming the argument, instead of an ``IndexError`` or ``TypeError`` deep inside.

The files are validated by their schemas (:mod:`roadheader.io.schemas`); these functions do the same for
values that arrive from Python: numbers must be real numbers (not strings, bytes, booleans or ``None``),
arrays must have the shape the function documents, choices must be among the valid ones.  Messages write
numbers with :func:`~roadheader.errors.fmt`; a range error names the value's unit.
"""

from __future__ import annotations

from collections.abc import Iterable
from numbers import Integral, Real

import numpy as np

from .errors import InputError, fmt


def choice(value, name: str, valid: Iterable[str]) -> str:
    """``value`` if it is one of ``valid``, else :class:`InputError` listing them."""
    valid = tuple(valid)
    if not isinstance(value, str) or value not in valid:
        shown = repr(str(value)) if isinstance(value, str) else fmt(value)
        raise InputError(f"{name}={shown:.60}; valid: {', '.join(map(repr, valid))}", key=name)
    return value


def _shown(x) -> str:
    """A value in a message: a number as people write it, anything else by its repr (at most 40 characters)."""
    return f"{fmt(x) if isinstance(x, (Real, np.bool_, np.ndarray)) else repr(x):.40}"


def _reject_non_numbers(x, name: str) -> None:
    if x is None or isinstance(x, (str, bytes, bytearray, bool, np.bool_)):
        raise InputError(f"{name} is {type(x).__name__} {_shown(x)}; give a number or an array of numbers", key=name)


def real_array(x, name: str, *, ndim: int | tuple[int, ...] | None = None, keep_float_dtype: bool = False,
               finite: bool = False) -> np.ndarray:
    """``x`` as a float array (float64, or its own wider float dtype with ``keep_float_dtype``).

    ``ndim``: the allowed number(s) of dimensions.  ``finite``: NaN and infinities are errors.
    Strings, bytes, booleans, ``None``, complex and object arrays are :class:`InputError`.
    """
    if type(x) is np.ndarray and (x.dtype == np.float64 or (keep_float_dtype and x.dtype.kind == "f")):
        a = x  # the common case, checked at the cost of a type test
    else:
        _reject_non_numbers(x, name)
        try:
            a = np.asarray(x)
        except (TypeError, ValueError) as exc:
            raise InputError(f"{name}: cannot be read as an array of numbers ({exc})", key=name) from None
        if a.dtype.kind not in "iuf" or a.dtype == object:
            raise InputError(f"{name} has elements of type {a.dtype}; give real numbers", key=name)
        a = a.astype(np.result_type(a.dtype, np.float64) if keep_float_dtype else np.float64, copy=False)
    allowed = (ndim,) if isinstance(ndim, int) else ndim
    if allowed is not None and a.ndim not in allowed:
        raise InputError(f"{name} has shape {a.shape}; expected {' or '.join(f'{d}-D' for d in allowed)}",
                         key=name)
    if finite and not np.isfinite(a).all():
        raise InputError(f"{name} contains NaN or infinite values; give finite numbers", key=name)
    return a


def vector(x, name: str, length: int = 3) -> np.ndarray:
    """A finite float64 vector of ``length`` elements."""
    a = real_array(x, name, finite=True)
    if a.shape != (length,):
        raise InputError(f"{name} has shape {a.shape}; give {length} numbers", key=name)
    return a


def _outside(name: str, v: float, unit: str, interval: str, bounds) -> InputError:
    """``name = v is outside interval unit``; ``v`` with all its digits if ``%.6g`` would show it equal to
    one of the ``bounds``."""
    shown = fmt(v)
    if shown in (fmt(b) for b in bounds if b is not None):
        shown = f"{v:.17g}"
    return InputError(f"{name} = {shown} is outside {interval}{' ' + unit if unit else ''}", key=name)


def real(x, name: str, *, unit: str, lo: float | None = None, hi: float | None = None, lo_open: bool = False,
         hi_open: bool = False) -> float:
    """A finite real number within ``[lo, hi]`` (ends open as asked); ``unit`` (``"mm"``, ``"MPa"``, ``"rad"``,
    ``""`` for a ratio) is what the error says the value and its range are in."""
    _reject_non_numbers(x, name)
    if isinstance(x, np.ndarray) and x.ndim == 0:
        x = x[()]
    if not isinstance(x, Real):
        raise InputError(f"{name} is {type(x).__name__}; give a real number", key=name)
    v = float(x)
    if not np.isfinite(v):
        raise InputError(f"{name} = {fmt(v)}; give a finite number", key=name)
    below = lo is not None and (v <= lo if lo_open else v < lo)
    above = hi is not None and (v >= hi if hi_open else v > hi)
    if below or above:
        interval = (f"{'(' if lo_open else '['}{'-inf' if lo is None else fmt(lo)}, "
                    f"{'inf' if hi is None else fmt(hi)}{')' if hi_open else ']'}")
        raise _outside(name, v, unit, interval, (lo, hi))
    return v


def integer(x, name: str, *, lo: int | None = None, hi: int | None = None) -> int:
    """An integer within ``[lo, hi]`` (booleans are not integers here): a count, so its range has no unit."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, Integral):
        raise InputError(f"{name} = {_shown(x)}; give a whole number", key=name)
    v = int(x)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise InputError(f"{name} = {v} is outside [{lo if lo is not None else '-inf'}, "
                         f"{hi if hi is not None else 'inf'}]", key=name)
    return v


def memory_budget() -> int:
    """Bytes one computation may hold in memory: half of this machine's physical memory."""
    import os

    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 2
    except (ValueError, OSError, AttributeError):
        return 8 << 30


def allocation(nbytes: float, what: str, hint: str = "") -> None:
    """:class:`~roadheader.errors.SizeError` saying how big it would be, if ``nbytes`` exceed the budget."""
    from .errors import SizeError

    budget = memory_budget()
    if nbytes > budget:
        raise SizeError(f"{what} would need {_bytes(nbytes)} of memory, more than the {_bytes(budget)} this "
                        f"machine allows one computation{'; ' + hint if hint else ''}")


def _bytes(n: float) -> str:
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"
