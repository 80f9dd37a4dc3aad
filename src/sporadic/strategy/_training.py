"""The imitator's skill set for living on its own: approach ball, push, approach charger.

* :func:`imitator_skills`, the imitator's skill set, with the learned approach-charger
  skill (:func:`learned_charger`, wrapped by :class:`ChargeOnArrival` to wait on the spot
  until charged) or its handcrafted stand-in :class:`ApproachCharger`.

Episodes of an agent (training, tests, living) are in :mod:`sporadic.strategy.episodes`.
"""

from __future__ import annotations

from sporadic.skills.base import Skill
from sporadic.skills.charger import ApproachCharger, ChargeOnArrival
from sporadic.skills.handcrafted import ApproachBall, PushBall
from sporadic.skills.wrappers import SearchFirst, Unstick

__all__ = [
    "CHARGER_SEED",
    "CHARGER_TRACES",
    "imitator_skills",
    "learned_charger",
]

CHARGER_TRACES = 2000
"""Exploration traces of the approach-charger skill that :func:`imitator_skills` learns."""
CHARGER_SEED = 1
"""Seed of that exploration and learning (``learn_approach_charger(rng=CHARGER_SEED)``)."""

_LEARNED_CHARGERS: dict[tuple[int, int], Skill] = {}


def learned_charger(n_traces: int = CHARGER_TRACES, seed: int = CHARGER_SEED) -> Skill:
    """The learned approach-charger skill, explored and learned once per process.

    ``learn_approach_charger(None, n_traces, rng=seed).skill`` (about 30 s wall for 2,000
    traces), kept for later calls with the same arguments; every call returns its own
    copy (a skill keeps its stopping rule's state).
    """
    import copy

    from sporadic.skills.explore import learn_approach_charger

    key = (int(n_traces), int(seed))
    if key not in _LEARNED_CHARGERS:
        _LEARNED_CHARGERS[key] = learn_approach_charger(None, key[0], rng=key[1]).skill
    return copy.deepcopy(_LEARNED_CHARGERS[key])


def imitator_skills(
    approach_ball: Skill | None = None,
    approach_charger: Skill | None = None,
    *,
    handcrafted_charger: bool = False,
    charger_traces: int = CHARGER_TRACES,
    charger_seed: int = CHARGER_SEED,
    reflexes: bool = True,
) -> list[Skill]:
    """The imitator's skill set: approach ball, approach goal (no lift), approach charger.

    Parameters
    ----------
    approach_ball : Skill, optional
        The learned approach-ball skill (``sporadic.skills.explore.learn_approach_ball``);
        default the handcrafted :class:`~sporadic.skills.handcrafted.ApproachBall`.
    approach_charger : Skill, optional
        The learned approach-charger skill (wrapped in :class:`ChargeOnArrival`); default
        the one :func:`learned_charger` learns (``charger_traces``, ``charger_seed``), or
        with ``handcrafted_charger`` the stand-in :class:`ApproachCharger`.
    handcrafted_charger : bool, default False
        Use the handcrafted stand-in instead of a learned charger (for comparison, and for
        fast tests: it needs no exploration).
    charger_traces, charger_seed : int
        Exploration of the default learned charger.
    reflexes : bool, default True
        What a robot that lives on its own needs besides its laws
        (:mod:`sporadic.skills.wrappers`): a given (learned) approach ball searches while no
        ball is in view (:class:`~sporadic.skills.wrappers.SearchFirst`), and every skill
        backs off when it drives but the robot does not move
        (:class:`~sporadic.skills.wrappers.Unstick`). False: the bare skills.

    Returns
    -------
    list of Skill
        ``[approach_ball, PushBall(), approach_charger]``. The approach goal without a lift
        is the handcrafted :class:`~sporadic.skills.handcrafted.PushBall` (get behind the
        ball, push it to the platform's side): the handcrafted ``ApproachGoal`` needs a
        lifted ball and gives up at once without one.
    """
    if approach_charger is not None and handcrafted_charger:
        raise ValueError(
            "approach_charger is given and handcrafted_charger=True; give one of them"
        )
    if handcrafted_charger:
        charger: Skill = ApproachCharger()
    else:
        inner = learned_charger(charger_traces, charger_seed) if approach_charger is None else (
            approach_charger
        )
        charger = ChargeOnArrival(inner)
    ball: Skill = ApproachBall() if approach_ball is None else approach_ball
    skills = [ball, PushBall(), charger]
    if reflexes:
        if approach_ball is not None:  # the handcrafted ApproachBall searches already
            skills[0] = SearchFirst(ball)
        skills = [Unstick(s) for s in skills]
    return skills
