"""Sizes read off the arrays a record holds (private; below every layer, like ``sporadic.rng``).

A record of arrays (an episode, a set of traces, RECOGNIZE's input) names its sizes --
``n_steps``, ``n_balls`` -- after the axis of the array they are read from;
:class:`Size` says that once per size instead of a property each.
"""

from __future__ import annotations

from typing import Any

__all__ = ["Size"]


class Size:
    """The read-only size ``int(obj.<array>.shape[axis])`` as an attribute, with its doc.

    Examples
    --------
    >>> import numpy as np
    >>> class Episode:
    ...     n_steps = Size("obs", 0, "Number of steps.")
    ...     def __init__(self, obs):
    ...         self.obs = obs
    >>> Episode(np.zeros((5, 2))).n_steps
    5
    """

    def __init__(self, array: str, axis: int, doc: str) -> None:
        self.array = array
        self.axis = axis
        self.__doc__ = doc

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        if obj is None:
            return self
        return int(getattr(obj, self.array).shape[self.axis])
