r"""Experience understood by imitation, credited to the strategy layer (end of Sec. 4).

RECOGNIZE explains a demonstration as transitions :math:`\Gamma` of the imitator's own
skills between its own regions. The strategy layer takes them as experience of source
"imitation" (:func:`credit_transitions`, weighted against the agent's own runs); a skill
learned for a missing link joins the SMDP as a new action, with :math:`\Gamma` and the gap
credited or not (:func:`integrate_skill`); the demonstrator's reward, which is not
observed, is taken from the rises of its visible well-being (:func:`credit_rewards`).

The imitation layer's results are read through the small protocols :class:`Gap` and
:class:`Understood` (a :class:`~sporadic.imitation.GapHint` and a
:class:`~sporadic.imitation.Recognition` have these attributes), so that the strategy layer
does not import the layer above it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from sporadic.skills.base import Skill
from sporadic.world import DRIVE_NAMES, Observation
from sporadic.world.drives import DELIVERY_GAIN

if TYPE_CHECKING:
    from sporadic.strategy.agent import Agent

__all__ = ["Gap", "Understood", "credit_rewards", "credit_transitions", "forget_task_rewards",
           "integrate_skill", "to_delivery_task"]


class _Link(Protocol):
    region_start: int
    region_end: int
    t_start: int
    t_end: int


class Gap(Protocol):
    """What :func:`integrate_skill` reads of a gap (a :class:`~sporadic.imitation.GapHint`)."""

    link: _Link


class Understood(Protocol):
    """What :func:`integrate_skill` reads of a :class:`~sporadic.imitation.Recognition`."""

    labels: np.ndarray
    transitions: Sequence[Any]


def credit_transitions(
    agent: Agent,
    transitions: Iterable[object],
    *,
    observations: np.ndarray | Sequence[Observation] | None = None,
    rewards: np.ndarray | None = None,
    dt: float | None = None,
    weight: float = 0.5,
) -> int:
    """Credit transitions understood by imitation to ``agent``'s model (source "imitation").

    Parameters
    ----------
    agent : Agent
        The imitator.
    transitions : iterable
        Objects with attributes ``s_from, skill, s_to, t_start, t_end`` (such as
        :class:`sporadic.imitation.Transition`) or tuples in that order: skill
        ``skill`` ran from region ``s_from`` over observation steps
        ``t_start .. t_end`` and ended in region ``s_to``.
    observations : ndarray of shape (T, d) or sequence of Observation, optional
        The (subjective) observations of the episode, as region vectors or
        Observations. If given, each transition is logged between
        ``observations[t_start]`` and ``observations[t_end]`` (which then decide its
        regions, also after later splits and merges); else between the regions'
        representative prototypes.
    rewards : ndarray of shape (n, n_drives), optional
        Reward per drive of each transition; default 0 (what the demonstrator got is
        not observed; its well-being is a summary, not a reward).
    dt : float, optional
        Seconds per observation step; default the world's control step.
    weight : float, default 0.5
        Weight of each credited transition relative to one own run.

    Returns
    -------
    int
        Number of transitions credited.
    """
    rows = []
    for k, t in enumerate(transitions):
        if hasattr(t, "s_from"):
            row = (t.s_from, t.skill, t.s_to, t.t_start, t.t_end)
        else:
            row = tuple(t)
            if len(row) != 5:
                raise ValueError(
                    f"transitions[{k}]: expected (s_from, skill, s_to, t_start, t_end); "
                    f"got {row!r}"
                )
        for name, v in zip(("s_from", "skill", "s_to", "t_start", "t_end"), row, strict=True):
            if isinstance(v, bool) or not isinstance(v, int | np.integer):
                raise TypeError(
                    f"transitions[{k}].{name}: expected an int; got {type(v).__name__}"
                )
        agent._check_skill_id(row[1])
        if row[4] <= row[3]:
            raise ValueError(
                f"transitions[{k}]: t_end ({row[4]}) must be after t_start ({row[3]})"
            )
        rows.append(tuple(int(v) for v in row))
    n, D = len(rows), len(DRIVE_NAMES)
    R = np.zeros((n, D)) if rewards is None else np.asarray(rewards, dtype=np.float64)
    if R.shape != (n, D) or not np.all(np.isfinite(R)):
        raise ValueError(
            f"rewards: expected a finite array of shape ({n}, {D}) (one row per "
            f"transition, one column per drive {DRIVE_NAMES}); got shape {R.shape}"
        )
    step = agent.dt if dt is None else float(dt)
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"dt: expected seconds > 0; got {dt!r}")
    if not (isinstance(weight, int | float) and math.isfinite(weight) and weight > 0):
        raise ValueError(f"weight: expected a finite number > 0; got {weight!r}")
    if observations is not None:
        if len(observations) and isinstance(observations[0], Observation):
            O = np.stack([agent.vector(o) for o in observations])  # noqa: E741
        else:
            O = np.asarray(observations, dtype=np.float64)  # noqa: E741
        if O.ndim != 2 or O.shape[1] != len(agent.fields) or not np.all(np.isfinite(O)):
            raise ValueError(
                f"observations: expected finite region vectors of shape (T, "
                f"{len(agent.fields)}) (fields {agent.fields}); got shape {O.shape}"
            )
        for k, (_, _, _, _, t1) in enumerate(rows):
            if t1 >= O.shape[0]:
                raise ValueError(
                    f"transitions[{k}]: t_end {t1} is past the {O.shape[0]} observations"
                )
    if n == 0:
        return 0
    agent._replan_if_stale()
    S = agent.layer.abstraction.n_regions_
    for k, (s0, _, s1, _, _) in enumerate(rows):
        for name, r in (("s_from", s0), ("s_to", s1)):
            if not 0 <= r < S:
                raise ValueError(
                    f"transitions[{k}].{name}: unknown region {r}; the agent has {S} "
                    f"regions (0..{S - 1})"
                )
    for k, (s0, b, s1, t0, t1) in enumerate(rows):
        tau = (t1 - t0) * step
        if observations is None:
            agent.layer.model.credit(s0, b, s1, rewards=R[k], duration=tau, weight=weight)
        else:
            agent.layer.log.append(O[t0], b, O[t1], R[k], tau, weight=weight, source="imitation")
    agent.layer.replan()
    return n


def credit_rewards(transitions: Sequence[Sequence[int]], wellbeing: np.ndarray | None,
                   n_obs: int, half: int = 2) -> np.ndarray:
    r"""Task reward to credit to each understood transition, from the visible well-being.

    The demonstrator's reward is not observed; its well-being :math:`e_t` (the mean of its
    drives' satisfactions) is. The rise of :math:`e_t` across a transition's span (for the
    last transition: up to the episode's end) is credited as task reward, one delivery
    (``RewardRule.delivery = 1``) per rise of ``DELIVERY_GAIN / n_drives``, the well-being
    step of one delivery. Energy rewards are 0.

    The rise is the net one, ``max(0, level(end) - level(start))``, each level the median of
    the ``2 * half + 1`` values around it: a seen well-being carries the observer's noise,
    and a sum of its positive steps (before session 11) counted that noise as reward -- on
    the society's windows 3-8 deliveries credited where one had been seen, and positive
    rewards on transitions that stay in their region, whose values then grew without bound.

    Returns
    -------
    ndarray of shape (len(transitions), 2)
    """
    R = np.zeros((len(transitions), len(DRIVE_NAMES)))
    if wellbeing is None or not len(transitions):
        return R
    e = np.asarray(wellbeing, dtype=np.float64)
    if e.shape != (n_obs,):
        raise ValueError(f"wellbeing has shape {e.shape}; expected ({n_obs},)")
    step = DELIVERY_GAIN / len(DRIVE_NAMES)

    def level(t: int) -> float:
        return float(np.median(e[max(0, t - half): t + half + 1]))

    last = max(range(len(transitions)), key=lambda k: transitions[k][4])
    for k, tr in enumerate(transitions):
        a, b = int(tr[3]), int(tr[4])
        if k == last:
            b = n_obs - 1
        R[k, 0] = max(0.0, level(min(b, n_obs - 1)) - level(a)) / step
    return np.round(R, 6)


def forget_task_rewards(agent: Agent, source: str = "own") -> int:
    """Set the task rewards of the agent's logged experiences of ``source`` to 0; replan.

    For a change of task. The imitator was trained on the edge task: a ball brought to the
    platform's edge rewarded, a delivery impossible without a lift, so every task reward in
    its own experience is an edge reward. As an agent of the delivery task (once it can
    lift) a ball at the edge is worth nothing (``RewardRule(edge=0)``); the experience keeps
    its transitions, durations and energy rewards, and its task values then come from
    deliveries only -- credited from the demonstration and its own. Left as they were, the
    habit's edge rewards outweighed the one credited delivery: the strategy pushed balls to
    the edge and never lifted. Returns the number of experiences changed.
    """
    log = agent.layer.log
    rows = np.flatnonzero(log.source_mask(source) & (log.rewards[:, 0] != 0.0))
    log.rewards[rows, 0] = 0.0
    model = agent.layer.model
    if hasattr(model, "counts_"):
        model.fit(log, agent.layer.abstraction)  # the means are sums over the log: rebuild
    agent.layer.replan()
    return int(rows.size)


def to_delivery_task(agent: Agent) -> None:
    """Make the imitator an agent of the delivery task, once it can lift.

    A ball at the edge no longer rewards it (``edge=0`` in its reward rule, the rest kept),
    neither from now on nor in what it did before (:func:`forget_task_rewards`), and its
    regions are no longer split or merged (``adapt_every=0``): with its task values flat
    until the first delivery, the merge rule would fold the regions the lift leads to (a ball
    held up) into others. The guided experiment's agent and a society learner on its
    acquisition.
    """
    agent.rewards = dataclasses.replace(agent.rewards, edge=0.0)
    agent.adapt_every = 0
    forget_task_rewards(agent)


def integrate_skill(
    agent: Agent,
    skill: Skill,
    hint: Gap,
    recognition: Understood,
    *,
    credit: bool = True,
    wellbeing: np.ndarray | None = None,
    region_vectors: np.ndarray | None = None,
    weight: float = 0.5,
) -> int:
    r"""Add a skill learned for a gap to the agent's SMDP and (optionally) credit :math:`\Gamma`.

    The skill becomes a new action (:meth:`~sporadic.strategy.Agent.add_skill`, untried
    everywhere). With ``credit``, the demonstration as now understood -- :math:`\Gamma`'s
    transitions and the gap itself as a run of the new skill from ``region_start`` to
    ``region_end`` -- is credited to the strategy layer as experience of source
    "imitation" (:func:`credit_transitions`, weight ``weight``), with task
    rewards from the well-being (:func:`credit_rewards`); the strategy is replanned either
    way. Without ``credit`` (the ablation) the agent has to find out by itself where the
    new skill helps.

    Parameters
    ----------
    agent : Agent
        The imitator.
    skill : Skill
        The skill learned for the gap (:attr:`GapSkillFit.skill`).
    hint : GapHint
        The gap the skill was learned for.
    recognition : Recognition
        Where :math:`\Gamma` comes from; its regions must be the agent's.
    credit : bool
        Credit :math:`\Gamma` and the gap (False: the ablation).
    wellbeing : ndarray of shape (T,), optional
        The demonstrator's well-being over the episode.
    region_vectors : ndarray of shape (T, d), optional
        The agent's region vectors of the subjective observations; with them the credited
        experience is logged between the real observations, and those at or after the
        gap's end that are novel to the agent (farther than its novelty radius from every
        prototype, such as a ball held up for a robot that never held one) first become
        prototypes of new regions, as its own novel observations do. Those before the gap
        are not added: the agent reaches them with its own skills, and seen from outside
        they are biased (a ball in the mouth looks smaller), so they belong to its own
        regions. Without vectors the experience is logged between the decoded regions'
        representatives.
    weight : float
        Weight of each credited transition relative to one own run.

    Returns
    -------
    int
        The new skill's id.
    """
    b = agent.add_skill(skill)
    if credit:
        n_obs = int(recognition.labels.shape[0])
        rows = [(t.s_from, t.skill, t.s_to, t.t_start, t.t_end)
                for t in recognition.transitions if t.t_end > t.t_start]
        g = hint.link
        rows.append((g.region_start, b, g.region_end, g.t_start, g.t_end))
        rows.sort(key=lambda r: r[3])
        R = credit_rewards(rows, wellbeing, n_obs)
        if region_vectors is not None:
            V = np.asarray(region_vectors, dtype=np.float64)
            if V.ndim != 2 or V.shape[0] != n_obs:
                raise ValueError(
                    f"region_vectors must have shape ({n_obs}, d), one per observation; got "
                    f"{V.shape}"
                )
            # only what follows the gap is new to the agent (a ball held up); what precedes
            # it, it reached with its own skills, and the other robot's view of it is biased
            ends = sorted({t for r in rows for t in (r[3], r[4]) if t >= hint.link.t_end})
            agent.layer.abstraction.extend(V[ends])
            agent.layer.replan()
        credit_transitions(agent, rows, observations=region_vectors, rewards=R, weight=weight)
    agent.layer.replan()
    return b
