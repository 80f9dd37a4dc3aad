"""The society's arena rules on their own: a teacher that yields, a learner that backs off.

Both are society-side reflexes (off by default; a robot living alone keeps its skills).
"""

from __future__ import annotations

import numpy as np
import pytest

from sporadic.society import Teacher
from sporadic.world import World, WorldConfig


def _jammed_teacher(yield_after: float) -> tuple[Teacher, World, list[np.ndarray]]:
    """A teacher whose world never steps: it commands, but does not move (jammed)."""
    w = World(WorldConfig(n_robots=1, n_balls=1))
    w.reset(robot_poses=[[0.0, 0.0, 0.0]], ball_positions=[[2.0, 0.0]])
    rng = np.random.default_rng(0) if yield_after > 0 else None
    t = Teacher(w, 0, yield_after=yield_after, yield_wait=(2.0, 2.0), rng=rng)
    obs, act = w.perceive(0), w.actuator_values(0)
    return t, w, [t.command(obs, act) for _ in range(120)]


def test_a_jammed_teacher_yields_reverses_then_waits_then_tries_again():
    t, w, cmds = _jammed_teacher(3.0)
    n = round(3.0 / w.config.control_dt)  # 30 steps of pushing without moving
    cmds = np.array(cmds)
    assert np.all(cmds[:n, 0] >= 0.1)  # the rule drives towards the ball
    back, wait = round(1.0 / w.config.control_dt), round(2.0 / w.config.control_dt)
    np.testing.assert_allclose(cmds[n:n + back, 0], -0.2)  # reverses for 1 s
    np.testing.assert_allclose(cmds[n + back:n + back + wait, :2], 0.0)  # stands for the wait
    assert cmds[n + back + wait, 0] >= 0.1  # and tries again
    assert t.n_yields == 2  # jammed still: it yields again after another 3 s
    # paddles and lift as the rule commanded while it yields (a held ball stays held)
    np.testing.assert_allclose(cmds[n:n + back + wait, 2:],
                               np.broadcast_to(cmds[n - 1, 2:], (back + wait, 2)))


def test_a_teacher_that_does_not_yield_pushes_on():
    t, _, cmds = _jammed_teacher(0.0)
    assert t.n_yields == 0 and np.all(np.array(cmds)[:, 0] >= 0.1)


def test_a_teacher_that_yields_needs_its_random_waits():
    w = World(WorldConfig(n_robots=1, n_balls=1))
    with pytest.raises(ValueError, match="rng"):
        Teacher(w, 0, yield_after=2.0)
    with pytest.raises(ValueError, match="yield_wait"):
        Teacher(w, 0, yield_after=2.0, yield_wait=(3.0, 1.0), rng=np.random.default_rng(0))


@pytest.mark.parametrize("free_face", [False, True])
def test_a_teacher_with_free_face_delivers_at_a_face_nobody_crowds(free_face):
    """Three robots stand at the platform's south face; the teacher comes from the south."""
    w = World(WorldConfig(n_robots=4, n_balls=1))
    (cx, cy), half = w.config.platform_center, 0.5 * w.config.platform_size
    crowd = [[cx - 0.45, cy - half - 0.45, 1.57], [cx, cy - half - 0.8, 1.57],
             [cx + 0.45, cy - half - 0.45, 1.57]]
    w.reset(robot_poses=[[cx + 1.2, cy - 3.2, 1.57], *crowd],
            ball_positions=[[cx + 1.2, cy - 2.7]])
    t = Teacher(w, 0, free_face=free_face)
    idle = np.tile([0.0, 0.0, 1.0, 0.0], (4, 1))
    delivered, normal = False, None
    for _ in range(900):
        cmds = idle.copy()
        cmds[0] = t.command(w.perceive(0), w.actuator_values(0))
        rep = w.step(cmds)
        goal = t.demo.skills["approach_goal"]
        if t.demo.current_skill == "approach_goal" and normal is None:
            normal = None if goal._normal is None else tuple(goal._normal)
        if any(r == 0 for _, r in rep.deliveries):
            delivered = True
            break
    if free_face:
        assert normal is not None and normal != (0.0, -1.0)  # not the crowded south face
        assert delivered
    else:
        assert normal == (0.0, -1.0)  # the face it is on the side of, crowded or not
