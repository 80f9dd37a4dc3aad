"""Model factories and the brute-force oracle for the imitation tests."""

import itertools
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.special import logsumexp

from sporadic.imitation import VOTE_FLOOR, RecognitionModel


def random_model(
    seed,
    n_obs,
    n_regions,
    n_skills,
    *,
    theta=0.5,
    density=0.6,
    zero_rows=0.2,
    unit_duration=0.2,
    exact_votes=0.1,
):
    """A valid random RecognitionModel; some rows untried, some durations exactly 1."""
    rng = np.random.default_rng(seed)
    log_e = rng.normal(-1.0, 1.0, size=(n_obs, n_regions))
    votes = rng.random((n_obs - 1, n_skills))
    mask = rng.random(votes.shape) < exact_votes
    votes[mask] = rng.integers(0, 2, mask.sum())
    app = rng.random((n_regions, n_skills))
    app[rng.random(app.shape) < 0.1] = 0.0
    trans = []
    for _ in range(n_skills):
        dense = rng.random((n_regions, n_regions)) * (rng.random((n_regions, n_regions)) < density)
        for s in range(n_regions):
            if dense[s].sum() == 0:
                dense[s, rng.integers(n_regions)] = 1.0
        dense /= dense.sum(axis=1, keepdims=True)
        dense[rng.random(n_regions) < zero_rows] = 0.0
        trans.append(sp.csr_array(dense))
    dur = 1.0 + rng.exponential(3.0, size=(n_regions, n_skills))
    dur[rng.random(dur.shape) < unit_duration] = 1.0
    prior = rng.random(n_regions) + 0.05
    log_prior = np.log(prior / prior.sum())
    return RecognitionModel(
        log_emission=log_e,
        step_votes=votes,
        applicability=app,
        transitions=trans,
        mean_duration=dur,
        log_prior=log_prior - logsumexp(log_prior),
        skill_names=[f"skill{b}" for b in range(n_skills)],
        theta=theta,
    )


def path_score(model, u, regions, skills, ends=False):
    """Log-score of a joint path on observations u..u+n, written from the model's definition.

    ``ends``: the last step's skill ends there (a segment a missing link follows).
    """
    n = len(skills)
    n_skills = model.n_skills
    p = model.p_stay()
    tr = [t.toarray() for t in model.transitions]
    pi = 1.0 / n_skills
    with np.errstate(divide="ignore"):
        score = model.log_prior[regions[0]] + (np.log(pi) if n else 0.0)  # first skill's choice
        for i in range(n + 1):
            score += model.log_emission[u + i, regions[i]]
        for i in range(n):
            w = model.step_votes[u + i, skills[i]] * model.applicability[regions[i], skills[i]]
            score += np.log(max(w, VOTE_FLOOR))
        for i in range(1, n + 1):
            sp_, bp, s, b = regions[i - 1], skills[i - 1], regions[i], None
            stay = p[sp_, bp] * (s == sp_)
            leave = (1.0 - p[sp_, bp]) * tr[bp][sp_, s]
            if i < n:
                b = skills[i]
                a = stay * (b == bp) + leave * pi
            else:
                a = leave if ends else stay + leave
            score += np.log(a)
    return float(score)


def brute_force(model, u, v, ends=False):
    """Best score over all (region, skill) paths on observations u..v.

    ``ends``: the last skill ends at v, unless no path can end there (then it may go on).
    """
    n = v - u
    best = -np.inf
    for regions in itertools.product(range(model.n_regions), repeat=n + 1):
        for skills in itertools.product(range(model.n_skills), repeat=n):
            best = max(best, path_score(model, u, regions, skills, ends))
    if ends and best == -np.inf:
        return brute_force(model, u, v)
    return best


def three_phase_model(seed, n_phase=30, noise_dips=0.05):
    """B (skill 0) -> missing link (no skill) -> G (skill 1), two regions per phase."""
    rng = np.random.default_rng(seed)
    n_obs = 3 * n_phase
    n_regions, n_skills = 6, 2
    truth_region = np.repeat(np.arange(n_regions), n_obs // n_regions)
    truth_label = np.repeat([0, -1, 1], n_phase)
    votes = rng.uniform(0.0, 0.25, size=(n_obs - 1, n_skills))
    for k in range(n_obs - 1):
        if truth_label[k] >= 0:
            votes[k, truth_label[k]] = rng.uniform(0.6, 0.95)
            if rng.random() < noise_dips:
                votes[k, truth_label[k]] = 0.3
    centres = np.arange(n_regions)
    pos = truth_region + rng.normal(0.0, 0.25, n_obs)
    log_e = -0.5 * ((pos[:, None] - centres[None]) / 0.5) ** 2
    log_e -= np.log(np.exp(log_e).sum(axis=1, keepdims=True))
    t0 = np.zeros((n_regions, n_regions))
    t0[0, 1] = t0[1, 2] = 1.0  # approach ball: region 0 -> 1 -> 2 (the ball)
    t1 = np.zeros((n_regions, n_regions))
    t1[4, 5] = t1[3, 4] = 1.0  # approach goal: region 3 -> 4 -> 5 (the platform)
    app = np.full((n_regions, n_skills), 0.1)
    app[[0, 1, 2], 0] = 1.0
    app[[3, 4, 5], 1] = 1.0
    model = RecognitionModel(
        log_emission=log_e,
        step_votes=votes,
        applicability=app,
        transitions=[sp.csr_array(t0), sp.csr_array(t1)],
        mean_duration=np.full((n_regions, n_skills), n_obs / n_regions),
        log_prior=np.log(np.full(n_regions, 1 / n_regions)),
        skill_names=["approach ball", "approach goal"],
        theta=0.5,
        wellbeing=np.linspace(0.2, 0.9, n_obs),
    )
    return model, truth_label, truth_region


@pytest.fixture(scope="session")
def helpers():
    return SimpleNamespace(
        random_model=random_model,
        path_score=path_score,
        brute_force=brute_force,
        three_phase_model=three_phase_model,
    )
