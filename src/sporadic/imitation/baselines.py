"""Baselines for the recognition evaluation table.

Both return a :class:`~sporadic.imitation.recognize.Recognition`, so they are scored with the
same metrics as :func:`~sporadic.imitation.recognize.recognize`.

``recognize_argmax``
    No temporal model: every step gets the skill with the largest full vote from the
    observation's own most probable region; a step no skill votes >= theta for is a missing
    link (the raw rule, no smoothing).
``recognize_greedy``
    The alternative Sec. 4.2 argues against: plain Viterbi over regions with the transitions
    of the imitator's *greedy* skill only, :math:`A_{g(s')}(s', s)`, and every step labelled with
    the greedy skill of its region. It ignores the votes, so it can neither tell which of its
    skills the demonstrator used nor find a missing link.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from sporadic._checks import check_theta
from sporadic.imitation._kernels import _Prepared, _SegmentPath
from sporadic.imitation.model import RecognitionModel
from sporadic.imitation.recognize import Recognition, _assemble, _collapse
from sporadic.imitation.segments import true_runs
from sporadic.imitation.viterbi import viterbi

__all__ = ["recognize_argmax", "recognize_greedy"]


def _check_model(model: object) -> RecognitionModel:
    if not isinstance(model, RecognitionModel):
        raise TypeError(f"model must be a RecognitionModel; got {type(model).__name__}")
    return model


def recognize_argmax(model: RecognitionModel, *, theta: float | None = None) -> Recognition:
    """Per-step arg-max of the votes, no temporal model.

    Parameters
    ----------
    model : RecognitionModel
        Emissions, votes and applicability (the SMDP is not used).
    theta : float in [0, 1], optional
        Missing-link threshold; default ``model.theta``.

    Returns
    -------
    Recognition
        ``decoding="argmax"``; regions are the per-observation arg-max of
        log_prior + log_emission; ``log_likelihood`` is None.

    Examples
    --------
    >>> import numpy as np, scipy.sparse as sp
    >>> m = RecognitionModel(
    ...     log_emission=np.zeros((4, 1)), step_votes=np.array([[.9, .1], [.2, .1], [.1, .8]]),
    ...     applicability=np.ones((1, 2)), transitions=[sp.csr_array(np.ones((1, 1)))] * 2,
    ...     mean_duration=np.full((1, 2), 2.0), log_prior=np.zeros(1), skill_names=["a", "b"])
    >>> recognize_argmax(m).labels.tolist()
    [0, -1, 1, 1]
    """
    model = _check_model(model)
    theta = model.theta if theta is None else check_theta(theta)
    prep = _Prepared(model)
    regions = prep.map_regions.astype(np.int64)
    full = model.step_votes * model.applicability[regions[:-1]]
    skills = np.argmax(full, axis=1).astype(np.int64)
    low = model.step_votes.max(axis=1) < theta
    transitions = []
    for a, b in true_runs(~low):
        path = _SegmentPath(a, 0.0, regions[a : b + 1], skills[a:b])
        transitions.extend(_collapse(prep, path))
    gaps = [(a, b, "votes") for a, b in true_runs(low)]
    return _assemble(prep, transitions, gaps, "argmax", theta, None)


def recognize_greedy(model: RecognitionModel, greedy: np.ndarray) -> Recognition:
    r"""Plain Viterbi on the greedy policy's transitions; labels are the greedy skill.

    Parameters
    ----------
    model : RecognitionModel
        Emissions, SMDP transitions and durations (the votes only score the runs).
    greedy : array_like of int, shape (S,)
        The imitator's greedy skill per region (from its strategy).

    Returns
    -------
    Recognition
        ``decoding="greedy"``, no missing links, ``log_likelihood`` the Viterbi
        log-probability of the region path under :math:`A_{g(s')}(s', s)` and the emissions.

    Examples
    --------
    >>> import numpy as np, scipy.sparse as sp
    >>> m = RecognitionModel(
    ...     log_emission=np.log([[.9, .1], [.9, .1], [.1, .9]]),
    ...     step_votes=np.array([[.1, .9], [.1, .9]]), applicability=np.ones((2, 2)),
    ...     transitions=[sp.csr_array(np.array([[0., 1.], [0., 1.]]))] * 2,
    ...     mean_duration=np.full((2, 2), 2.0), log_prior=np.log([.5, .5]),
    ...     skill_names=["a", "b"])
    >>> rec = recognize_greedy(m, greedy=[0, 0])
    >>> rec.regions.tolist(), rec.labels.tolist()
    ([0, 0, 1], [0, 0, 0])
    """
    model = _check_model(model)
    g = np.asarray(greedy)
    if g.shape != (model.n_regions,) or not np.issubdtype(g.dtype, np.integer):
        raise ValueError(
            f"greedy must be an integer array of shape (S,) = ({model.n_regions},), one skill "
            f"per region; got dtype {g.dtype} and shape {g.shape}"
        )
    if (g < 0).any() or (g >= model.n_skills).any():
        raise ValueError(
            f"greedy must hold skill indices in [0, {model.n_skills}); got {g.tolist()}"
        )
    prep = _Prepared(model)
    trans = sp.csr_array((model.n_regions, model.n_regions))
    for b in range(model.n_skills):
        rows = sp.diags_array((g == b).astype(np.float64))
        trans = trans + rows @ model.observation_transition(b)
    trans = sp.csr_array(trans)
    trans.eliminate_zeros()
    log_trans = sp.csr_array((np.log(trans.data), trans.indices, trans.indptr), shape=trans.shape)
    path, logprob = viterbi(model.log_prior, log_trans, model.log_emission)
    seg = _SegmentPath(0, logprob, path, g[path[:-1]].astype(np.int64))
    return _assemble(prep, _collapse(prep, seg), [], "greedy", model.theta, logprob)
