"""Online recognition of a seen window, hints, and hints of one gap combined.

:func:`recognize_window` is the staged experiment's recognition (perspective transform,
bootstrap of the observation noise, the RECOGNIZE input, the ``viterbi`` decoder; see
``sporadic.experiments.paper.prepare_model``) applied to a sighting window with the
observer's *own current* knowledge -- its regions and SMDP as they are at that moment of
its life. Everything comes from :mod:`sporadic.imitation`'s public API.

Hints of one gap (:class:`HintPool`): two hints are of the same gap when their goals
change the same perception fields in the same directions (the ``kind`` by which
:func:`~sporadic.imitation.gap_hints` merges sub-gaps). The combined hint has the
per-field medians of their goals' targets and origins (o_b and o_a) and of their start
conditions' o_a: each sighting is a noisy, partial view of the same change, and the
median of several is steadier than any one. The path to the start is the commonest one.

A start is *reachable* (:func:`reachable_start`) only when its o_a shows the ball in view
and inside the image: a window seen in part can put o_a where the ball was out of the
observer's view of the other robot (o_a's ball fields all 0) or at the image's rim, and a
learner whose own skills end with the ball in its mouth never gets there (on seed 101, a
learner spent 70 bouts on a combined start whose median had no ball in view). Such starts
are left out of the median; a gap with no reachable start waits for another sighting.
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sporadic.imitation import (
    GapHint,
    build_recognition_model,
    change_noise,
    perspective_transform,
    recognize,
)
from sporadic.world import OBS_FIELDS

__all__ = ["HintPool", "RecognitionSettings", "Sighting", "gap_kind", "reachable_start",
           "recognize_window"]

START_RIM: float = 0.95
"""|x_b|, |y_b| (image fractions) beyond which a start's ball is at the image's rim."""


@dataclass(frozen=True)
class RecognitionSettings:
    """Perspective, vote and decoder settings (the paper experiment's defaults)."""

    smooth: int = 5
    """Frames of the moving average on the seen track."""
    max_gap: int = 5
    """Longest run of unseen frames bridged by interpolation."""
    floor_tolerance: float = 0.05
    """A ball seen less than this (m) above the floor lies on it."""
    vote_window: int = 9
    """Steps (odd) of the median error change a vote is computed from."""
    noise_draws: int = 4
    """Draws of the bootstrap of the observation noise."""
    theta: float = 0.5
    """Missing-link threshold on the votes."""
    min_gap: int = 10
    """Shortest unexplained run (steps) that counts as a missing link."""
    min_explained: int = 3
    """Shortest explained run between two missing links that survives."""
    evidence_tolerance: float = 4.0
    """Noise standard deviations by which a change must leave the own range."""


@dataclass
class Sighting:
    """One recognised window: who saw whom, when, and what came of it.

    Attributes
    ----------
    observer, target : int
    time : float
        Simulated time (s) at the window's end.
    seen_fraction : float
        Fraction of the window's steps in which the target was in sight.
    n_steps : int
    target_depth : int
        The target's chain depth at that time (0 a teacher, k >= 1 learned by imitation at
        depth k, -1 it could not lift).
    target_lifted : bool
        Whether the window's true labels include the lift (scoring only).
    n_links : int
        Missing links RECOGNIZE found.
    false_links : int
        Missing links although every true skill of the window was in the observer's
        repertoire (scoring only).
    hints : int
        Hints made from the links.
    score : float
        Mean log-probability per step of the decoded path (how well the window was explained).
    """

    observer: int
    target: int
    time: float
    seen_fraction: float
    n_steps: int
    target_depth: int
    target_lifted: bool
    n_links: int = 0
    false_links: int = 0
    hints: int = 0
    score: float = float("nan")


def recognize_window(knowledge: Any, observed: Any, world_config: Any,
                     settings: RecognitionSettings, rng: np.random.Generator):
    """RECOGNIZE one sighting window with the observer's knowledge.

    Returns
    -------
    (Recognition, SubjectiveEpisode) or None
        None when the window cannot be transformed (too few seen frames).
    """
    s = settings

    def transform(ep):
        return perspective_transform(ep, world_config, max_gap=s.max_gap, smooth=s.smooth,
                                     floor_tolerance=s.floor_tolerance)

    try:
        sub = transform(observed)
    except ValueError:
        return None
    if len(sub) < s.vote_window + 2:
        return None
    noise = change_noise(observed, transform, knowledge.error_fns, window=s.vote_window,
                         n_draws=s.noise_draws, rng=rng)
    step_noise = change_noise(observed, transform, knowledge.error_fns, window=s.vote_window,
                              n_draws=s.noise_draws, rng=rng, span=s.vote_window)
    model = build_recognition_model(knowledge, sub, noise=noise, theta=s.theta,
                                    novelty_noise=step_noise,
                                    novelty_tolerance=s.evidence_tolerance,
                                    novelty_span=s.vote_window)
    rec = recognize(model, decoding="viterbi", min_gap=s.min_gap,
                    min_explained=s.min_explained, evidence_reach=s.vote_window // 2)
    return rec, sub


def gap_kind(hint: GapHint) -> tuple:
    """The goal's fields and the signs of their changes: which gap a hint is of."""
    g = hint.goal
    sign = np.sign(g.change[[OBS_FIELDS.index(d) for d in g.dims]])
    return g.dims, tuple(int(v) for v in sign)


def reachable_start(hint: GapHint, rim: float = START_RIM) -> bool:
    """Whether the hint's start o_a has the ball in view (``w_b > 0``) inside the image."""
    x_b, y_b, w_b = (float(v) for v in hint.start.obs[:3])
    return w_b > 0.0 and abs(x_b) < rim and abs(y_b) < rim


@dataclass
class _Entry:
    hint: GapHint
    recognition: Any
    wellbeing: np.ndarray
    region_vectors: np.ndarray
    sighting: int


@dataclass
class HintPool:
    """The hints one robot has gathered, grouped by the gap they are of."""

    entries: dict[tuple, list[_Entry]] = field(default_factory=dict)

    def add(self, hint: GapHint, recognition: Any, wellbeing: np.ndarray,
            region_vectors: np.ndarray, sighting: int) -> tuple:
        """Add one hint (from sighting number ``sighting``); returns its gap's kind."""
        k = gap_kind(hint)
        self.entries.setdefault(k, []).append(
            _Entry(hint, recognition, wellbeing, region_vectors, sighting))
        return k

    def best_kind(self, novel_only: bool = True) -> tuple | None:
        """The gap to explore: the novel one seen most often, then the longest (or None).

        Only gaps with at least one reachable start (:func:`reachable_start`) count.

        A goal is novel when none of its fields is one the robot's own skills move (for the
        lift: ``h_b``). A gap over fields it moves itself is a new way to a known kind of
        change -- the charger rule seen from outside, say, which is not among the skills
        it recognises with -- and is not explored unless ``novel_only`` is False.
        """
        kinds = [k for k in self.entries
                 if (self.entries[k][0].hint.goal.novel or not novel_only)
                 and any(reachable_start(e.hint) for e in self.entries[k])]
        if not kinds:
            return None

        def steps(k: tuple) -> int:
            return sum(e.hint.link.t_end - e.hint.link.t_start for e in self.entries[k])

        # as the guided experiment orders hints: novel first, then the longer gaps (the lift
        # rising is longer than the lift coming down after the release)
        return min(kinds, key=lambda k: (not self.entries[k][0].hint.goal.novel,
                                         -len(self._usable(k)), -steps(k), k))

    def _usable(self, kind: tuple) -> list[_Entry]:
        """``kind``'s entries with a reachable start (all of them if none has one)."""
        es = self.entries.get(kind, [])
        return [e for e in es if reachable_start(e.hint)] or es

    def sightings(self, kind: tuple) -> list[int]:
        """The sightings whose hints went into ``kind``'s combined hint."""
        return [e.sighting for e in self._usable(kind)]

    def combined(self, kind: tuple) -> tuple[GapHint, _Entry]:
        """The combined hint of one gap, and the entry whose recognition is credited.

        The credited entry is the one whose own goal is nearest the combined one. Entries
        whose start is not reachable (:func:`reachable_start`) are left out unless no
        entry's is.
        """
        if kind not in self.entries:
            raise KeyError(f"no hints of the gap {kind!r}")
        es = self._usable(kind)
        if len(es) == 1:
            return es[0].hint, es[0]
        goals = [e.hint.goal for e in es]
        target = np.median([g.target for g in goals], axis=0)
        origin = np.median([g.origin for g in goals], axis=0)
        span = np.maximum(np.abs(target - origin), 1e-6)
        goal = dataclasses.replace(goals[0], target=target, origin=origin, span=span)
        start_obs = np.median([e.hint.start.obs for e in es], axis=0)
        start = dataclasses.replace(es[0].hint.start, obs=start_obs)
        path = Counter(e.hint.path for e in es).most_common(1)[0][0]
        near = min(es, key=lambda e: float(np.abs(e.hint.goal.target - target).sum()))
        hint = dataclasses.replace(near.hint, goal=goal, start=start, path=path)
        return hint, near
