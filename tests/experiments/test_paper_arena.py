"""The paper's experiment in another arena, end to end, on the tiny budget of test_paper.py.

The platform and the charger stand elsewhere (and the platform is lower and smaller):
the imitator lives in that arena, the demonstrator delivers onto that platform, the
perspective transform and the error functions measure against it, and recognition still
finds the lift as the missing link.
"""

from __future__ import annotations

import numpy as np
import pytest

from sporadic.experiments.config import resolve_config
from sporadic.experiments.paper import (
    METHODS,
    PaperConfig,
    TrainedImitator,
    _training_key,
    observe_demonstration,
    recognize_episode,
    train_imitator,
)
from sporadic.skills.errors import GOAL_DISTANCE, approach_goal_error
from sporadic.world import Arena

ELSEWHERE = Arena(platform_center=(-2.5, 2.0), platform_size=0.9, platform_height=0.26,
                  charger_center=(3.5, -3.0))
TINY = PaperConfig(approach_ball_traces=600, life_seconds=500.0, noise_draws=4, arena=ELSEWHERE)


def test_the_arena_is_a_config_section_and_the_default_keeps_the_cache_key():
    cfg = resolve_config(PaperConfig, overrides=["arena.platform_center=-2.5,2.0",
                                                 "arena.platform_height=0.26"])
    assert cfg.arena.platform_center == (-2.5, 2.0) and cfg.arena.platform_height == 0.26
    # a cached imitator of another arena is never reused; the default arena keeps its key
    assert _training_key(cfg) != _training_key(PaperConfig())
    assert _training_key(PaperConfig(arena=Arena())) == _training_key(PaperConfig())


@pytest.mark.slow
def test_the_paper_experiment_runs_end_to_end_with_the_platform_elsewhere(tmp_path):
    imitator = train_imitator(TINY, cache_dir=tmp_path)
    assert imitator.arena == ELSEWHERE
    # its approach-goal error is the arena's: the goal distance of a 0.9 m platform
    goal_err = imitator.knowledge.error_fns[1]
    o = np.array([[0.0, 0.0, 0.0, 0.3, 0.5 * 0.9 + GOAL_DISTANCE - 0.5 + 1.0, 0.0]])
    assert float(goal_err(o)[0]) == pytest.approx(1.0)
    assert float(approach_goal_error(o)[0]) == pytest.approx(0.95)  # the default's differs
    again = TrainedImitator.load(imitator.path)
    assert again.arena == ELSEWHERE
    assert float(again.knowledge.error_fns[1](o)[0]) == pytest.approx(1.0)

    found = 0
    for seed in (3, 4):
        demo = observe_demonstration(imitator, seed, "lift", TINY)
        assert demo.delivered  # onto the platform at (-2.5, 2.0)
        ball = demo.episode.balls[-1, 0]
        assert np.all(np.abs(ball[:2] - np.array(ELSEWHERE.platform_center)) <= 0.45)
        assert ball[2] == pytest.approx(ELSEWHERE.platform_height + 0.11, abs=0.03)
        res = recognize_episode(imitator, demo, METHODS, TINY)
        found += res["viterbi"].metrics["link_found"]
    assert found >= 1
