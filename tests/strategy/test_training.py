"""The imitator's skill set for living on its own (strategy/_training.py)."""

from __future__ import annotations

import numpy as np
import pytest

from sporadic.skills import LearnedSkill, SearchFirst, Unstick
from sporadic.skills.charger import ChargeOnArrival
from sporadic.skills.explore import learn_approach_charger
from sporadic.skills.handcrafted import ApproachBall, PushBall
from sporadic.strategy import ApproachCharger, imitator_skills
from sporadic.strategy._training import learned_charger


def test_imitator_skills_default_to_the_learned_charger_and_keep_the_stand_in():
    learned = imitator_skills(charger_traces=150, charger_seed=3, reflexes=False)
    assert [s.name for s in learned] == ["approach_ball", "push_ball", "approach_charger"]
    assert isinstance(learned[2], ChargeOnArrival) and isinstance(learned[2].skill, LearnedSkill)
    ref = learn_approach_charger(None, 150, rng=3).skill
    for c, c_ref in zip(learned[2].skill.coefs, ref.coefs, strict=True):
        np.testing.assert_array_equal(c, c_ref)
    again = learned_charger(150, 3)  # learned once per process, a fresh copy each call
    assert again is not learned[2].skill and again.degrees == ref.degrees
    assert isinstance(
        imitator_skills(handcrafted_charger=True, reflexes=False)[2], ApproachCharger
    )
    # by default each skill has the stall reflex, a given approach ball searches first
    ball = ref  # any learned skill will do here
    wrapped = imitator_skills(ball, charger_traces=150, charger_seed=3)
    assert [s.name for s in wrapped] == [ball.name, "push_ball", "approach_charger"]
    assert all(isinstance(s, Unstick) for s in wrapped)
    assert isinstance(wrapped[0].skill, SearchFirst) and wrapped[0].skill.skill is ball
    assert isinstance(wrapped[2].skill, ChargeOnArrival)
    hand = imitator_skills(handcrafted_charger=True)
    assert type(hand[0].skill).__name__ == "ApproachBall"  # searches by itself
    with pytest.raises(ValueError, match="handcrafted_charger"):
        imitator_skills(approach_charger=ref, handcrafted_charger=True)


def test_the_learned_charger_is_learned_once_and_every_call_gets_its_own_copy():
    a, b = learned_charger(150, 3), learned_charger(150, 3)
    assert a is not b
    for ca, cb in zip(a.coefs, b.coefs, strict=True):
        np.testing.assert_array_equal(ca, cb)
    a.coefs[0][:] = 0.0  # a copy's state is its own
    assert np.any(learned_charger(150, 3).coefs[0] != 0.0)


def test_the_handcrafted_set_needs_no_exploration_and_wraps_every_skill():
    bare = imitator_skills(handcrafted_charger=True, reflexes=False)
    assert [type(s) for s in bare] == [ApproachBall, PushBall, ApproachCharger]
    wrapped = imitator_skills(handcrafted_charger=True)
    assert [type(s.skill) for s in wrapped] == [ApproachBall, PushBall, ApproachCharger]
    assert all(isinstance(s, Unstick) for s in wrapped)
