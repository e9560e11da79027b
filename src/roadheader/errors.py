"""Typed exceptions.  Every message is one line that says what is wrong and what would be valid.

The CLI prints ``error: <message>`` and exits with status 2 for any
:class:`RoadheaderError`; library users catch the subclass they care about.
"""

from __future__ import annotations

import copy

import numpy as np


class RoadheaderError(Exception):
    """Base class of every error roadheader raises on purpose."""


class InputError(RoadheaderError, ValueError):
    """A file, key, column or value is missing, malformed or out of its valid range."""


class ProfileError(InputError):
    """A motion profile is inconsistent or incomplete (e.g. an over-specified trapezoid that disagrees)."""


class RowError(RoadheaderError):
    """An error that concerns one state (one row of a table, one time of a run).

    ``index`` is the 0-based state index; further keyword details (``key``,
    ``value``, ``interval``, ``ratio``) become attributes.  With ``errors="nan"``
    the forward kinematics turns these into NaN instead of raising.
    """

    def __init__(self, message: str, *, index: int | None = None, **details):
        super().__init__(message)
        self.index = index
        for name, value in details.items():
            setattr(self, name, value)

    def relocated(self, prefix: str, index: int) -> RowError:
        """The same error with a location ``prefix`` before its message and an absolute ``index``."""
        new = copy.copy(self)
        new.args = (f"{prefix}{self.args[0]}",)
        new.index = index
        return new


class NonFiniteError(RowError, InputError):
    """A state value is NaN, infinite or empty; ``key`` names the quantity."""


class LimitError(RowError, InputError):
    """An actuator stroke lies outside the machine's ``[limits]``; ``key`` names the actuator."""


class UnreachableError(RowError, ValueError):
    """A lift-cylinder length outside the loop's reachable interval: ``value`` (mm), ``interval`` (lo, hi) mm."""


class SingularPoseError(RowError, ValueError):
    """The lift cylinder is in line with the boom pivot (b1 = 0): omega2 is unbounded.

    ``ratio`` is |b1| / (|d_xy| |r3_xy|), 0 at the singularity.
    """


class ConvergenceError(RowError, RuntimeError):
    """Newton's method on the loop did not converge for a state."""


def flag_rows(mask, make_error, issues: list | None) -> None:
    """Report the states where ``mask`` is true.

    ``make_error(i)`` builds the exception for the first such state ``i``.  With
    ``issues is None`` it is raised; otherwise ``(mask, error)`` is appended, so the
    caller can set the dependent quantities of those rows to NaN and count them.
    """
    mask = np.asarray(mask, dtype=bool)
    if not mask.any():
        return
    error = make_error(int(np.argmax(mask)))
    if issues is None:
        raise error
    issues.append((mask, error))


def settle(issues: list, errors: str, n: int) -> np.ndarray:
    """After collecting row issues: with ``errors="raise"`` raise the earliest row's error, else return the
    ``(n,)`` mask of bad rows."""
    if not issues:
        return np.zeros(n, dtype=bool)
    if errors == "raise":
        raise min((err for _, err in issues), key=lambda err: err.index)
    return np.logical_or.reduce([mask for mask, _ in issues])
