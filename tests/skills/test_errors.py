import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sporadic.skills.errors import (
    BALL_NOT_IN_VIEW_ERROR,
    ERROR_FUNCTIONS,
    GOAL_BEARING_WEIGHT,
    GOAL_DISTANCE,
    GRIP_TARGET,
    LIFT_TARGET,
    NOT_HELD_PENALTY,
    approach_ball_error,
    approach_charger_error,
    approach_goal_error,
    lift_error,
)
from sporadic.world import Observation


def obs(x=0.0, y=0.0, w=0.0, h=0.0, dz=3.0, tz=0.0, dc=4.0, tc=0.0, view=None):
    return Observation(x, y, w, h, dz, tz, w > 0 if view is None else view, dc, tc, 1.0)


def test_eq1_hand_computed_values():
    x, y, w = GRIP_TARGET
    assert approach_ball_error(obs(x, y, w)) == 0.0
    # d = 0.3 (horizontal offset), dr = 0.4 -> e = 0.5
    assert approach_ball_error(obs(x + 0.3, y, w - 0.4)) == pytest.approx(0.5)
    # larger than the gripping size is not "missing" size
    assert approach_ball_error(obs(x, y - 0.3, w + 0.1)) == pytest.approx(0.3)
    assert approach_ball_error(obs()) == BALL_NOT_IN_VIEW_ERROR


def test_not_in_view_error_exceeds_every_in_view_error():
    g = np.linspace(-1, 1, 21)
    xs, ys = np.meshgrid(g, g)
    o = np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, 1e-3), np.zeros((xs.size, 3))])
    assert approach_ball_error(o).max() < BALL_NOT_IN_VIEW_ERROR


def test_lift_goal_and_charger_errors_hand_computed():
    assert lift_error(obs(h=0.0)) == pytest.approx(LIFT_TARGET)
    assert lift_error(obs(h=LIFT_TARGET)) == 0.0
    e = approach_goal_error(obs(h=0.39, dz=GOAL_DISTANCE + 0.3, tz=0.8))
    assert e == pytest.approx(math.hypot(0.3, GOAL_BEARING_WEIGHT * 0.8))
    assert approach_goal_error(obs(h=0.0, dz=GOAL_DISTANCE, tz=0.0)) == NOT_HELD_PENALTY
    assert approach_charger_error(obs(dc=0.1, tc=2.0)) == pytest.approx(0.2 * 2.0 * 0.1)
    assert approach_charger_error(obs(dc=3.2, tc=0.0)) == pytest.approx(3.0)


@settings(max_examples=50, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(-1, 1),
            st.floats(-1, 1),
            st.floats(0, 1),
            st.floats(0, 0.5),
            st.floats(0, 14),
            st.floats(-math.pi, math.pi),
            st.floats(0, 14),
            st.floats(-math.pi, math.pi),
        ),
        min_size=1,
        max_size=20,
    )
)
def test_vectorised_errors_equal_per_observation_errors(rows):
    observations = [obs(*r) for r in rows]
    full = np.array([o.full_vector() for o in observations])
    six = np.array([o.vector() for o in observations])
    for name, fn in ERROR_FUNCTIONS.items():
        one = np.array([fn(o) for o in observations])
        assert np.all(one >= 0.0)
        assert fn(full) == pytest.approx(one), name
        if name != "approach_charger":
            assert fn(six) == pytest.approx(one), name
            assert fn(six.reshape(1, -1, 6)).shape == (1, len(rows))


def test_errors_reject_wrong_shapes_with_named_fields():
    with pytest.raises(ValueError, match=r"\(\.\.\., 6\)"):
        approach_ball_error(np.zeros((3, 5)))
    with pytest.raises(ValueError, match="d_c"):
        approach_charger_error(np.zeros((3, 6)))
