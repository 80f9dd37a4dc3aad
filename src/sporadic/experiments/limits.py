"""Allowed values of numeric config fields, checked when a config is constructed.

A config class declares the range of each numeric field in a class variable ``LIMITS``
and calls :func:`check_limits` first thing in its ``__post_init__``::

    @dataclass(frozen=True)
    class ExploreConfig:
        seed: int = 0
        n_traces: int = 1000
        LIMITS: ClassVar[Limits] = {"seed": at_least(0), "n_traces": at_least(1)}

        def __post_init__(self) -> None:
            check_limits(self)

A limit on a tuple field applies to every item; ``ordered=True`` also asks for
``items[0] <= items[1] <= ...`` (a range such as ``(low, high)``). Every float, with or
without a limit, must be finite: ``nan`` is never a budget, and an infinite one never
ends. A wrong value raises :class:`~sporadic.experiments.config.ConfigError` whose
message is one line naming the field, what is allowed and what came::

    n_traces must be an int >= 1, got 0

The config layer checks ``--set`` and TOML values against the same limits before it builds
anything, so the error names where the value came from, and ``--show-config`` lists them.

Examples
--------
>>> from dataclasses import dataclass
>>> from typing import ClassVar
>>> @dataclass(frozen=True)
... class Cfg:
...     window: int = 9
...     theta: float = 0.5
...     LIMITS: ClassVar[Limits] = {"window": odd(at_least(1)), "theta": PROBABILITY}
...     def __post_init__(self):
...         check_limits(self)
>>> Cfg(window=4)
Traceback (most recent call last):
...
sporadic.experiments.config.ConfigError: window must be an odd int >= 1, got 4
>>> PROBABILITY.describe(float)
'a number in [0, 1]'
"""

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = [
    "PROBABILITY",
    "Limit",
    "Limits",
    "at_least",
    "check_limits",
    "check_value",
    "even",
    "greater_than",
    "in_range",
    "limit_of",
    "odd",
]


@dataclass(frozen=True)
class Limit:
    """The allowed values of one numeric field (or of each item of a tuple field)."""

    low: float | None = None
    """Smallest allowed value (None: no bound)."""
    high: float | None = None
    """Largest allowed value (None: no bound)."""
    low_open: bool = False
    """The value must be strictly above ``low``."""
    high_open: bool = False
    """The value must be strictly below ``high``."""
    parity: int | None = None
    """1: odd ints only, 0: even ints only."""
    ordered: bool = False
    """Tuple fields: items must not decrease (a ``(low, high)`` range)."""

    def allows(self, value: float) -> bool:
        """Whether one number is allowed (finite, in range, of the parity)."""
        if isinstance(value, float) and not math.isfinite(value):
            return False
        if self.low is not None and (value <= self.low if self.low_open else value < self.low):
            return False
        if self.high is not None and (
            value >= self.high if self.high_open else value > self.high
        ):
            return False
        return self.parity is None or (isinstance(value, int) and value % 2 == self.parity)

    def describe(self, tp: Any) -> str:
        """What is allowed, in words: ``"an odd int >= 1"``, ``"a number in [0, 1]"``."""
        kind = "int" if tp is int else "number"
        if self.parity is not None:
            kind = ("even " if self.parity == 0 else "odd ") + kind
        article = "an" if kind[0] in "aeiou" else "a"
        if self.low is not None and self.high is not None:
            lo, hi = "(" if self.low_open else "[", ")" if self.high_open else "]"
            return f"{article} {kind} in {lo}{_num(self.low)}, {_num(self.high)}{hi}"
        if self.low is not None:
            return f"{article} {kind} {'>' if self.low_open else '>='} {_num(self.low)}"
        if self.high is not None:
            return f"{article} {kind} {'<' if self.high_open else '<='} {_num(self.high)}"
        return f"{article} finite {kind}" if kind == "number" else f"{article} {kind}"


Limits = Mapping[str, Limit]
"""A config class's ``LIMITS``: field name -> its limit."""

PROBABILITY = Limit(0.0, 1.0)
"""A probability (or a fraction): a number in [0, 1]."""


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else repr(float(x))


def at_least(low: float) -> Limit:
    """``value >= low``."""
    return Limit(low=low)


def greater_than(low: float) -> Limit:
    """``value > low``."""
    return Limit(low=low, low_open=True)


def in_range(low: float, high: float, *, low_open: bool = False, high_open: bool = False,
             ordered: bool = False) -> Limit:
    """``low <= value <= high`` (``<`` on an open side)."""
    return Limit(low, high, low_open, high_open, ordered=ordered)


def odd(limit: Limit = Limit()) -> Limit:
    """``limit`` and odd (a window centred on a step)."""
    return dataclasses.replace(limit, parity=1)


def even(limit: Limit = Limit()) -> Limit:
    """``limit`` and even (a video side the H.264 encoder accepts)."""
    return dataclasses.replace(limit, parity=0)


def limit_of(cls: type, name: str) -> Limit | None:
    """The limit config class ``cls`` declares for field ``name`` (None if it has none)."""
    limits = getattr(cls, "LIMITS", None) or {}
    return limits.get(name)


def check_value(value: Any, limit: Limit | None, tp: Any, key: str) -> str | None:
    """Why ``value`` breaks ``limit`` (one line naming ``key``), or None when it is allowed.

    Non-finite floats are refused with or without a limit; ``None`` (an optional field
    left unset) is always allowed.
    """
    if value is None or isinstance(value, bool):
        return None
    items = tuple(value) if isinstance(value, (tuple, list)) else (value,)
    numbers = [v for v in items if isinstance(v, (int, float)) and not isinstance(v, bool)]
    if limit is None:
        bad = [v for v in numbers if isinstance(v, float) and not math.isfinite(v)]
        if bad:
            return f"{key} must be finite, got {_shown(value)}"
        return None
    what = limit.describe(tp)
    if isinstance(value, (tuple, list)):
        if not all(limit.allows(v) for v in numbers):
            return f"{key} must hold items that are each {what}, got {_shown(value)}"
        if limit.ordered and any(a > b for a, b in zip(numbers, numbers[1:], strict=False)):
            return f"{key} must be a range (low, high) with low <= high, got {_shown(value)}"
        return None
    if numbers and not limit.allows(numbers[0]):
        return f"{key} must be {what}, got {_shown(value)}"
    return None


def _shown(value: Any) -> str:
    if isinstance(value, (tuple, list)):
        return "(" + ", ".join(_shown(v) for v in value) + ")"
    return repr(value)


def check_limits(config: Any) -> None:
    """Check every field of ``config`` against its class's ``LIMITS`` (and finiteness).

    Raises
    ------
    ConfigError
        One line: the first field at fault, what is allowed, what came.
    """
    from sporadic.experiments.config import ConfigError

    cls = type(config)
    limits = getattr(cls, "LIMITS", None) or {}
    names = {f.name for f in dataclasses.fields(config)}
    unknown = sorted(set(limits) - names)
    if unknown:
        raise TypeError(f"{cls.__name__}.LIMITS names fields it does not have: {unknown}")
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        why = check_value(value, limits.get(f.name), _leaf_type(f.type), f.name)
        if why is not None:
            raise ConfigError(why, key=f.name)


def _leaf_type(tp: Any) -> Any:
    text = tp if isinstance(tp, str) else (tp.__name__ if isinstance(tp, type) else repr(tp))
    return int if text.startswith(("int", "tuple[int")) else float
