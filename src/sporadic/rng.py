"""Random numbers: one way to turn a seed into a generator, and named independent streams.

Every function that draws accepts ``seed`` as ``None | int | numpy.random.Generator``
(scikit-learn's ``check_random_state``): :func:`check_random_state` turns it into a
:class:`numpy.random.Generator`, passing a generator through unchanged so that a caller can
thread one stream through several calls.

Independent streams of one trial (its demonstration, its exploration, its tests, ...) are
:func:`stream` children of the trial's seed, named in :data:`STREAMS`: a name says what the
stream is for, and two names never share a stream. Their keys are the numbers the
experiments used before they had names, so that every recorded result stays reproducible.
"""

from __future__ import annotations

import numbers

import numpy as np

__all__ = ["STREAMS", "check_random_state", "stream"]

#: Named streams of a trial: name -> the key of its SeedSequence child of the trial's seed.
STREAMS: dict[str, int] = {
    # the guided-exploration experiment (sporadic.experiments.guided), per trial seed
    "guided.two_gap_demonstration": 2,
    "guided.agent": 3,
    "guided.unguided": 5,
    "guided.gap1": 7,
    "guided.gap2": 8,
    "guided.precheck": 41,
    "guided.practice": 31,
    "guided.video": 61,
    "guided.test": 97,
    "guided.final_test": 98,
    # learn-strategy (sporadic.experiments.stages), per stage seed
    "strategy.agent": 10,
    "strategy.life": 11,
    "strategy.edge_test": 12,
    "strategy.living": 13,
    # own moved dimensions (guided and society), per imitator seed
    "imitator.own_moves": 11,
    # the paper's experiment (sporadic.experiments.paper), per demonstration seed: one
    # stream per variant (key: its index in paper.VARIANTS), the noise bootstraps
    "paper.lift": 0,
    "paper.push": 1,
    "paper.skillset": 2,
    "paper.wander": 3,
    "paper.vote_noise": 7,
    "paper.evidence_noise": 8,
    "paper.field_noise": 9,
    # learn-skills (sporadic.experiments.stages): the check runs of each learned skill
    "skills.check.approach-ball": 100,
    "skills.check.approach-charger": 101,
    # imitation baselines (sporadic.experiments.peers), per trial seed
    "peers.expert_demonstrations": 71,
    "peers.random_exploration": 73,
    "peers.test": 97,
}


def check_random_state(seed: int | np.random.Generator | None, name: str = "seed"
                       ) -> np.random.Generator:
    """A :class:`numpy.random.Generator` from ``None``, an int or a Generator.

    A Generator is returned as it is (the caller's stream goes on); an int or None seeds a
    new one (``numpy.random.default_rng``).

    Examples
    --------
    >>> g = np.random.default_rng(0)
    >>> check_random_state(g) is g
    True
    >>> bool(check_random_state(3).integers(100) == np.random.default_rng(3).integers(100))
    True
    >>> check_random_state(1.5)
    Traceback (most recent call last):
    ...
    TypeError: seed: expected an int, a numpy Generator or None; got float
    """
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is None or (isinstance(seed, numbers.Integral) and not isinstance(seed, bool)):
        return np.random.default_rng(None if seed is None else int(seed))
    raise TypeError(
        f"{name}: expected an int, a numpy Generator or None; got {type(seed).__name__}"
    )


def stream(seed: int, name: str, *keys: int) -> np.random.Generator:
    """The named independent stream ``name`` of the trial seeded ``seed``.

    ``keys`` tell apart repeated uses of one stream (e.g. the practice after batch ``k``).

    Examples
    --------
    >>> a, b = stream(0, "guided.test"), stream(0, "guided.final_test")
    >>> bool(a.integers(2**32) != b.integers(2**32))
    True
    >>> names = {(n.split(".")[0], k) for n, k in STREAMS.items()}
    >>> len(names) == len(STREAMS)  # no two names of one experiment share a key
    True
    >>> try:
    ...     stream(0, "guided.tset")
    ... except ValueError as e:
    ...     print(str(e).split(";")[0])
    stream: unknown name 'guided.tset'
    """
    if name not in STREAMS:
        raise ValueError(
            f"stream: unknown name {name!r}; the named streams are {sorted(STREAMS)} "
            f"(add one to sporadic.rng.STREAMS)"
        )
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise TypeError(f"seed: expected an int trial seed; got {type(seed).__name__}")
    return np.random.default_rng([int(seed), STREAMS[name], *(int(k) for k in keys)])
