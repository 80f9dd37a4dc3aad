"""The stage commands' figures: drawn from small hand-made data, one panel per quantity."""

import io
from types import SimpleNamespace

import numpy as np

from sporadic.report import fig_stages


def _png(fig):
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def test_exploration_traces_shows_held_times_errors_and_actions():
    traces = SimpleNamespace(n_traces=4, A=np.array([[0.1, 0.0], [-0.1, 0.2], [0.0, 0.0],
                                                     [0.3, -0.1]]), act_names=("v", "omega"))
    e0, e1 = np.array([1.0, 2.0, 1.5, 0.5]), np.array([0.5, 2.0, 1.0, 0.5])
    fig = fig_stages.exploration_traces(traces, "approach_ball", e0, e1, e0 - e1 > 0,
                                        np.array([1.0, 2.0, 0.5, 3.0]))
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[:3] == ["4 traces, 6 s simulated", "approach_ball error: 50% of traces kept",
                          "actions A"]
    assert _png(fig)[:8] == b"\x89PNG\r\n\x1a\n"


def test_degree_search_has_one_panel_per_steered_actuator():
    learner = SimpleNamespace(
        heldout_errors_=[np.array([0.3, 0.1, 0.09]), np.array([0.2, 0.2]), None],
        heldout_se_=[np.full(3, 0.01), np.full(2, 0.01), None],
        degrees_=np.array([1, 0, 0]), error_threshold=0.15, act_names_=("v", "omega", "lift"),
        n_clusters_=12, n_components_=2)
    fig = fig_stages.degree_search(learner, [0, 1], "approach_ball")
    assert [ax.get_ylabel() for ax in fig.axes] == ["held-out RMSE of v", "held-out RMSE of omega"]
    assert "12 representatives, 2 PCA dims" in fig.get_suptitle()


def test_strategy_figures_and_the_drive_trace():
    log = SimpleNamespace(t=np.array([10.0, 20.0, 40.0]), n_regions=np.array([1, 2, 2]),
                          episode_start=np.array([0.0, 25.0]),
                          episode_success=np.array([True, False]),
                          rewards=np.array([[0.5, 0.0], [0.0, -0.1], [1.0, 0.0]]))
    regions = fig_stages.strategy_regions(log)
    assert regions.axes[0].get_ylabel() == "regions"
    rewards = fig_stages.strategy_rewards(log, ("task", "energy"))
    per_episode = rewards.axes[1].get_lines()
    np.testing.assert_allclose(per_episode[0].get_ydata(), [0.5, 1.0])  # task, per episode
    run = SimpleNamespace(skill=1, duration=2.0, t_start=5.0)
    trace = {"t_step": np.arange(3.0), "battery": np.array([0.3, 0.29, 0.28]),
             "t_run": np.array([0.0, 1.0]), "motivations": np.array([[0.5, 0.7], [0.4, 0.7]]),
             "runs": [run], "start": 4.0}
    fig = fig_stages.drive_trace(trace, ("approach_ball", "push_ball"), ("task", "energy"))
    bars = fig.axes[1].patches
    assert len(bars) == 1 and bars[0].get_x() == 1.0 and bars[0].get_width() == 2.0
    assert _png(fig)[:4] == b"\x89PNG"
