"""Argument checks shared by the public functions of every layer (private: they name them).

Each check names the argument, what was expected and what came (STYLE.md, Errors); a wrong
type is a ``TypeError``, a wrong value a ``ValueError``. Like :mod:`sporadic.rng`, this module
sits below the layers and imports none of them.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable

import numpy as np


def check_type(value: object, cls: type | tuple[type, ...], name: str, hint: str = "") -> None:
    """Raise ``TypeError`` unless ``value`` is a ``cls``; ``hint`` says how to make one.

    >>> check_type(3, int, "n")
    >>> check_type("3", int, "n", " (a count)")
    Traceback (most recent call last):
    ...
    TypeError: n must be an int (a count); got str
    """
    if not isinstance(value, cls):
        names = " or ".join(c.__name__ for c in (cls if isinstance(cls, tuple) else (cls,)))
        article = "an" if names[0].lower() in "aeiou" else "a"
        raise TypeError(f"{name} must be {article} {names}{hint}; got {type(value).__name__}")


def check_id(name: str, value: object, n: int, kind: str, unknown: Callable[[], str]) -> int:
    """An id in ``0 .. n - 1`` (of a region, a skill), as an int; ``unknown()`` says why not.

    The messages start with the argument's name (the strategy layer's style).

    >>> check_id("skill", 1, 2, "skill", lambda: "no such skill")
    1
    >>> check_id("skill", 2, 2, "skill", lambda: "no such skill")
    Traceback (most recent call last):
    ...
    ValueError: skill: no such skill
    """
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise TypeError(f"{name}: expected an int {kind} id; got {type(value).__name__}")
    if not 0 <= value < n:
        raise ValueError(f"{name}: {unknown()}")
    return int(value)


def check_theta(value: object, name: str = "theta") -> float:
    """A threshold compared with votes: a real number in [0, 1], as a float."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number in [0, 1]; got {type(value).__name__}")
    theta = float(value)
    if not 0.0 <= theta <= 1.0:
        raise ValueError(f"{name} must lie in [0, 1] (it is compared with votes); got {value!r}")
    return theta


def check_steps(name: str, value: object, least: int) -> int:
    """A number of steps: an integer >= ``least``, as an int."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer >= {least}; got {type(value).__name__}")
    if int(value) < least:
        raise ValueError(f"{name} must be >= {least} (a number of steps); got {value}")
    return int(value)


def check_count(name: str, value: object) -> int:
    """A number of steps >= 1."""
    return check_steps(name, value, 1)


def check_reach(name: str, value: object) -> int:
    """A distance in steps >= 0."""
    return check_steps(name, value, 0)


def readonly(arr: np.ndarray) -> np.ndarray:
    """``arr``, made read-only in place (results and validated inputs are not edited)."""
    arr.flags.writeable = False
    return arr
