"""Helpers of the society tests."""

import numpy as np
import pytest

from sporadic.imitation import MissingLink
from sporadic.imitation.guided import ExplorationGoal, GapHint, StartCondition


def _make_hint(o_a_h, o_b_h, start_xb, moved=("x_b",)):
    change = np.zeros(6)
    change[3] = 20.0
    goal = ExplorationGoal(dims=("h_b",), target=np.array([o_b_h]), origin=np.array([o_a_h]),
                           span=np.array([abs(o_b_h - o_a_h)]), change=change,
                           scale=np.full(6, 0.01), moved=moved)
    start = StartCondition(region=0, obs=np.array([start_xb, -0.4, 0.45, o_a_h, 1.0, 0.2]))
    return GapHint(link=MissingLink(5, 20, 0, 1, "votes"), goal=goal, start=start, path=(0,))


@pytest.fixture
def make_hint():
    """``make_hint(o_a_h, o_b_h, start_xb, moved=("x_b",))``: a lift-like GapHint."""
    return _make_hint
