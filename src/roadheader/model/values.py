"""Value semantics for the frozen model dataclasses: read-only arrays, equality, a hash, per-instance caches.

A dataclass holding NumPy arrays cannot use the generated ``__eq__`` (an array comparison has no single truth
value) nor a hash.  :func:`value_class` gives it both from the fields marked for comparison: arrays compare by
dtype, shape and exact contents, so equal machines are interchangeable as cache and sweep keys.
"""

from __future__ import annotations

import dataclasses

import numpy as np

#: Attributes with this prefix are per-instance caches: not fields, not compared, not pickled.
CACHE_PREFIX = "_cache_"


def frozen(a, dtype=float) -> np.ndarray:
    """A read-only C-contiguous copy of ``a``."""
    out = np.array(a, dtype=dtype, order="C")
    out.flags.writeable = False
    return out


def cached(obj, name: str, make):
    """``make(obj)``, computed once per instance of a frozen object and kept on it.

    This is how derived constants are attached to immutable model objects without a global cache.
    """
    slot = CACHE_PREFIX + name
    value = obj.__dict__.get(slot)
    if value is None:
        value = make(obj)
        object.__setattr__(obj, slot, value)
    return value


def _canonical(value):
    if isinstance(value, np.ndarray):
        return ("ndarray", value.dtype.str, value.shape, value.tobytes())
    if isinstance(value, (list, tuple)):
        return tuple(_canonical(v) for v in value)
    if isinstance(value, dict):
        return tuple(sorted((k, _canonical(v)) for k, v in value.items()))
    if isinstance(value, float) and value == 0.0:
        return 0.0  # -0.0 and 0.0 are the same quantity
    return value


def value_class(cls):
    """Give a ``@dataclass(frozen=True, eq=False)`` class ``__eq__`` and ``__hash__`` over its compared fields."""
    names = tuple(f.name for f in dataclasses.fields(cls) if f.compare)

    def key(self):
        return cached(self, "key", lambda s: (type(s).__qualname__,) + tuple(_canonical(getattr(s, n)) for n in names))

    def __eq__(self, other):
        if other.__class__ is not self.__class__:
            return NotImplemented
        return self is other or key(self) == key(other)

    def __hash__(self):
        return cached(self, "hash", lambda s: hash(key(s)))

    def __getstate__(self):
        # Caches belong to one process: a hash of strings differs between interpreters (hash randomization).
        return {k: v for k, v in self.__dict__.items() if not k.startswith(CACHE_PREFIX)}

    cls.__eq__ = __eq__
    cls.__hash__ = __hash__
    cls.__getstate__ = __getstate__
    return cls
