import numpy as np
import pytest
from matplotlib.image import imread

from sporadic.report.fig2 import plot_fig2
from sporadic.skills import SkillLearner, make_traces


def quad_law(S):
    return np.column_stack([0.3 * S[:, 4] ** 2 - 0.2 * S[:, 5] + 0.1, 0.4 * S[:, 6],
                            0 * S[:, 0], 0 * S[:, 0]])


@pytest.fixture(scope="module")
def learner():
    tr, e = make_traces(800, law=quad_law, latent_dim=2, rng=0, action_noise=0.01)
    return SkillLearner(error_threshold=0.03, cluster_threshold=0.0, random_state=0).fit(tr, e)


def test_fig2_has_one_panel_per_degree_tried(tmp_path, learner):
    assert learner.degrees_[0] == 2
    p1 = plot_fig2(learner, tmp_path / "a0.png", actuator=0, dpi=50)
    p2 = plot_fig2(learner, tmp_path / "a1.png", actuator="a1", dpi=50)
    img1, img2 = imread(p1), imread(p2)
    # width is 3.6 in per panel: 3 panels (d = 0, 1, 2) vs 2 panels (d = 0, 1)
    assert img1.shape[1] == round(3 * 3.6 * 50)
    assert img2.shape[1] == round(2 * 3.6 * 50)
    assert img1.std() > 0.05  # something was drawn


def test_fig2_comes_from_the_fit(tmp_path, learner):
    tr, e = make_traces(800, law=lambda S: 2 * quad_law(S), latent_dim=2, rng=0)
    other = SkillLearner(error_threshold=0.03, cluster_threshold=0.0, random_state=0,
                         max_degree=2).fit(tr, e)
    a = imread(plot_fig2(learner, tmp_path / "a.png", dpi=40))
    b = imread(plot_fig2(other, tmp_path / "b.png", dpi=40))
    assert a.shape != b.shape or not np.array_equal(a, b)


def test_fig2_clear_errors(tmp_path, learner):
    with pytest.raises(RuntimeError, match="fitted"):
        plot_fig2(SkillLearner(), tmp_path / "x.png")
    with pytest.raises(ValueError, match="not one of"):
        plot_fig2(learner, tmp_path / "x.png", actuator="nope")
    with pytest.raises(ValueError, match="two different PCA dimensions"):
        plot_fig2(learner, tmp_path / "x.png", dims=(0, 0))
