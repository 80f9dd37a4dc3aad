"""The way to the charger round the platform: geometry against a visibility-graph oracle."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from sporadic.skills import LearnedSkill
from sporadic.skills.errors import (
    WAY_FIELDS,
    approach_charger_error,
    approach_charger_way_error,
    way_columns,
    way_to_charger,
)
from sporadic.skills.explore import with_way_columns
from sporadic.skills.traces import Traces
from sporadic.world import Observation
from sporadic.world.perception import OBS_ALL_FIELDS


def _row(dz, tz, dc, tc):
    o = np.zeros(10)
    o[OBS_ALL_FIELDS.index("d_z")], o[OBS_ALL_FIELDS.index("theta_z")] = dz, tz
    o[OBS_ALL_FIELDS.index("d_c")], o[OBS_ALL_FIELDS.index("theta_c")] = dc, tc
    return o


def _seg_dist(a, b, c):
    """Distance of point c from segment a-b."""
    d = b - a
    t = np.clip(np.dot(c - a, d) / max(np.dot(d, d), 1e-300), 0.0, 1.0)
    return float(np.linalg.norm(a + t * d - c))


def _oracle(p, c, r, n=720):
    """Shortest path from the origin to c that keeps out of the disc (p, r), on a
    visibility graph over a fine polygon circumscribing the disc; (length, first bearing)."""
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    rr = r / math.cos(math.pi / n)
    pts = np.vstack([[0.0, 0.0], c, p + rr * np.column_stack([np.cos(ang), np.sin(ang)])])
    i, j = np.triu_indices(len(pts), k=1)
    a, b = pts[i], pts[j]
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
    clear = np.linalg.norm(a + t[:, None] * d - p, axis=1) >= r * (1 - 1e-9)
    # polygon sides (tangent to the disc at their midpoints) are always free
    side = (i >= 2) & ((j - i == 1) | ((i == 2) & (j == len(pts) - 1)))
    ok = clear | side
    w = np.linalg.norm(d[ok], axis=1)
    g = sp.csr_array((w, (i[ok], j[ok])), shape=(len(pts), len(pts)))
    dist, pred = dijkstra(g, directed=False, indices=0, return_predecessors=True)
    k = 1
    while pred[k] != 0:
        k = pred[k]
    return float(dist[1]), math.atan2(pts[k][1], pts[k][0])


@pytest.mark.parametrize(
    ("dz", "tz", "dc", "tc"),
    [(2.0, 0.0, 5.0, 0.05), (2.0, 0.1, 5.0, -0.05), (1.5, 2.5, 6.0, 2.3),
     (3.0, -1.0, 4.5, -1.2), (1.3, 0.4, 9.0, 0.35)],
)
def test_way_round_the_disc_equals_the_visibility_graph_shortest_path(dz, tz, dc, tc):
    r = 1.0
    d_w, theta_w = way_to_charger(_row(dz, tz, dc, tc), clearance=r)
    p = dz * np.array([math.cos(tz), math.sin(tz)])
    c = dc * np.array([math.cos(tc), math.sin(tc)])
    assert _seg_dist(np.zeros(2), c, p) < r  # the platform is in the way
    length, bearing = _oracle(p, c, r)
    assert d_w == pytest.approx(length, rel=2e-4)
    assert abs((theta_w - bearing + math.pi) % (2 * math.pi) - math.pi) < 0.01


def test_way_is_the_straight_line_where_the_platform_is_not_in_the_way():
    rng = np.random.default_rng(0)
    rows = np.array([_row(rng.uniform(2, 8), rng.uniform(-3, 3), rng.uniform(0.1, 9),
                          rng.uniform(-3, 3)) for _ in range(200)])
    d_w, theta_w = way_to_charger(rows, clearance=1.0)
    free = np.array([_seg_dist(np.zeros(2), o[7] * np.array([math.cos(o[8]), math.sin(o[8])]),
                               o[4] * np.array([math.cos(o[5]), math.sin(o[5])])) >= 1.0
                     for o in rows])
    assert free.sum() > 100
    np.testing.assert_array_equal(d_w[free], rows[free, 7])
    np.testing.assert_array_equal(theta_w[free], rows[free, 8])
    np.testing.assert_allclose(approach_charger_way_error(rows[free]),
                               approach_charger_error(rows[free]))
    assert np.all(d_w[~free] > rows[~free, 7])  # a detour is longer


def test_inside_the_disc_the_way_heads_out_on_the_charger_side():
    # platform 0.5 m ahead, charger far ahead and a little to the left
    d_w, theta_w = way_to_charger(_row(0.5, 0.0, 8.0, 0.02), clearance=1.0)
    assert math.pi / 2 < theta_w < math.pi  # left and away from the platform
    d_w2, theta_w2 = way_to_charger(_row(0.5, 0.0, 8.0, -0.02), clearance=1.0)
    assert theta_w2 == pytest.approx(-theta_w) and d_w2 == pytest.approx(d_w)
    # continuous across the disc's boundary
    out = way_to_charger(_row(1.0 + 1e-9, 0.0, 8.0, 0.02), clearance=1.0)
    inside = way_to_charger(_row(1.0 - 1e-9, 0.0, 8.0, 0.02), clearance=1.0)
    assert out[0] == pytest.approx(inside[0], abs=1e-6)
    assert out[1] == pytest.approx(inside[1], abs=1e-4)


def test_way_of_an_observation_equals_the_way_of_its_vector():
    o = Observation(0.0, 0.0, 0.0, 0.0, 1.4, 0.3, False, 7.0, 0.25, 0.5)
    one = way_to_charger(o)
    assert isinstance(one[0], float)
    np.testing.assert_allclose(way_columns(o.full_vector()), one)
    assert approach_charger_way_error(o) == pytest.approx(
        float(approach_charger_way_error(o.full_vector()[None, :])[0]))


def test_learned_skill_over_way_columns_acts_the_same_on_observations_and_rows(tmp_path):
    from sporadic.skills.pipeline import SkillLearner

    rng = np.random.default_rng(1)
    n, steps = 60, 4
    A = np.column_stack([rng.uniform(0, 0.5, n), rng.uniform(-2, 2, n), np.zeros(n), np.zeros(n)])
    obs_rows = np.array([_row(rng.uniform(1, 6), rng.uniform(-3, 3), rng.uniform(1, 9),
                              rng.uniform(-3, 3)) for _ in range(n * steps)])
    obs_rows[:, OBS_ALL_FIELDS.index("d_c")] -= np.tile(np.arange(steps) * 0.3, n)
    tr = Traces(A, np.zeros((n * steps, 4)), obs_rows, np.full(n, steps),
                act_names=("v", "omega", "paddle", "lift"), obs_names=OBS_ALL_FIELDS)
    wide = with_way_columns(tr)
    assert wide.obs_names[-2:] == WAY_FIELDS
    learner = SkillLearner(situation=("v", "omega", *WAY_FIELDS), random_state=0,
                           cluster_threshold=0.5).fit(wide, approach_charger_way_error)
    skill = learner.to_skill("approach_charger", approach_charger_way_error, goal_error=0.05)
    skill.save(tmp_path / "c.npz")
    again = LearnedSkill.load(tmp_path / "c.npz", error=approach_charger_way_error)
    obs = Observation(0.0, 0.0, 0.0, 0.0, 1.2, 0.1, False, 6.0, 0.05, 0.5)
    act = np.array([0.2, 0.0, 1.0, 0.0])
    np.testing.assert_array_equal(skill.act(obs, act), again.act(obs, act))
    row = np.concatenate([obs.full_vector(), way_columns(obs.full_vector())])
    np.testing.assert_array_equal(skill.act(obs, act), skill.act(row, act))
    with pytest.raises(ValueError, match="10 observation fields"):
        with_way_columns(wide)
