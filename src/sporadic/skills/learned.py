"""A skill learned by the pipeline of Sec. 3.2, and its file format.

``LearnedSkill`` is pure data (z-scoring, PCA axes, polynomial exponents and coefficients)
plus the error function it was learned from. Applying it (DESIGN.md Sec. 3, step 6): map
the current situation ``(I, O)`` into PCA space, evaluate the per-actuator polynomials to
get the action ``A``, and command ``I + A`` (or ``A`` for set-point actions). It ends when
its error reaches ``goal_error`` or has not improved for ``patience`` steps.

File format ``sporadic.learned_skill/1`` (one ``.npz``, read with ``allow_pickle=False``,
so loading never runs code): arrays ``situation_index``, ``scaler_mean``,
``scaler_scale``, ``pca_mean``, ``components``, ``z_range``, ``action_range``, and
``powers_<i>`` / ``coefs_<i>`` per actuator ``i``; and ``meta``, a JSON string with
``format``, ``name``, ``action_kind``, ``act_names``, ``obs_names``,
``situation_columns``, ``goal_error``, ``patience``, ``min_delta``, ``clip``,
``error_name`` and ``degrees``. The error function is code
and is therefore not stored: give it again to :meth:`LearnedSkill.load` (``error_name``
records which one it was).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .errors import WAY_FIELDS, way_columns
from .pipeline import polynomial_design
from .traces import ACTION_KINDS

__all__ = ["LearnedSkill"]

_FORMAT = "sporadic.learned_skill/1"


def _obs_vector(obs: Any, obs_names: Sequence[str]) -> np.ndarray:
    """An Observation as the vector the skill was trained on.

    The paper's o (6 fields) or all fields (``Observation.full_vector``), followed by the
    derived :data:`~sporadic.skills.errors.WAY_FIELDS` if the skill was trained with them;
    arrays pass through (a 10-column array gets the derived columns appended likewise).
    """
    n_obs = len(obs_names)
    derived = tuple(obs_names[-len(WAY_FIELDS):]) == WAY_FIELDS
    if hasattr(obs, "vector"):
        vec = obs.vector()
        if len(vec) != n_obs and hasattr(obs, "full_vector"):
            vec = obs.full_vector()
    else:
        vec = obs
    vec = np.asarray(vec, dtype=np.float64).reshape(-1)
    if derived and vec.size == n_obs - len(WAY_FIELDS):
        vec = np.concatenate([vec, way_columns(vec)])
    return vec


class LearnedSkill:
    """A skill whose action law was learned from exploration traces.

    Implements the skill protocol of :mod:`sporadic.skills.base` (``name``,
    ``error(obs)``, ``start(obs)``, ``act(obs, actuators)``, ``done(obs)``). Build it
    with :meth:`from_learner` (or ``SkillLearner.to_skill``) or :meth:`load`.

    Parameters
    ----------
    name : str
    error : callable
        ``error(obs) -> float``, the error function the skill was learned from (Eq. 1
        for approach ball); called with whatever observation ``act``/``done`` receive.
    situation_index : ndarray of int, shape (D,)
        Columns of ``concat(I, O)`` that form the situation.
    scaler_mean, scaler_scale, pca_mean : ndarray of shape (D,)
    components : ndarray of shape (k, D)
        See :class:`~sporadic.skills.pipeline.SituationPCA`.
    powers, coefs : sequence of ndarray
        Per actuator: monomial exponents (n_monomials, k) and coefficients.
    act_names, obs_names : sequence of str
    action_kind : {"delta", "setpoint"}
    z_range : ndarray of shape (2, k), optional
        Min and max of the training PCA coordinates; with ``clip`` a situation outside
        is projected onto this box first, so that the polynomial is not extrapolated.
    action_range : ndarray of shape (2, n_act), optional
        Min and max of the training actions; with ``clip`` actions are clipped to it.
    goal_error : float or None
        ``done`` is True once ``error(obs) <= goal_error``.
    patience : int
        ``done`` is True after this many steps without an error improvement.
    min_delta : float
        An improvement must lower the best error so far by more than this.
    clip : bool
    error_name : str or None
        Name of the error function, for the file.
    """

    def __init__(
        self,
        name: str,
        *,
        error: Callable[[Any], float],
        situation_index: np.ndarray,
        scaler_mean: np.ndarray,
        scaler_scale: np.ndarray,
        pca_mean: np.ndarray,
        components: np.ndarray,
        powers: Sequence[np.ndarray],
        coefs: Sequence[np.ndarray],
        act_names: Sequence[str],
        obs_names: Sequence[str],
        action_kind: str = "delta",
        z_range: np.ndarray | None = None,
        action_range: np.ndarray | None = None,
        goal_error: float | None = None,
        patience: int = 10,
        min_delta: float = 0.0,
        clip: bool = True,
        error_name: str | None = None,
    ) -> None:
        if not callable(error):
            raise TypeError(f"error must be callable (obs -> float); got {type(error).__name__}")
        if action_kind not in ACTION_KINDS:
            raise ValueError(f"action_kind must be one of {ACTION_KINDS}; got {action_kind!r}")
        if int(patience) != patience or patience < 1:
            raise ValueError(f"patience must be a positive integer; got {patience}")
        self.name = str(name)
        self._error = error
        self.situation_index = np.asarray(situation_index, dtype=np.int64)
        self.scaler_mean = np.asarray(scaler_mean, dtype=np.float64)
        self.scaler_scale = np.asarray(scaler_scale, dtype=np.float64)
        self.pca_mean = np.asarray(pca_mean, dtype=np.float64)
        self.components = np.atleast_2d(np.asarray(components, dtype=np.float64))
        self.powers = [np.asarray(p, dtype=np.int64) for p in powers]
        self.coefs = [np.asarray(c, dtype=np.float64) for c in coefs]
        self.act_names = tuple(act_names)
        self.obs_names = tuple(obs_names)
        self.action_kind = action_kind
        k = self.components.shape[0]
        self.z_range = None if z_range is None else np.asarray(z_range, dtype=np.float64)
        self.action_range = (
            None if action_range is None else np.asarray(action_range, dtype=np.float64)
        )
        self.goal_error = None if goal_error is None else float(goal_error)
        self.patience = int(patience)
        self.min_delta = float(min_delta)
        self.clip = bool(clip)
        self.error_name = error_name
        if len(self.powers) != len(self.act_names) or len(self.coefs) != len(self.act_names):
            raise ValueError(
                f"need one polynomial per actuator ({len(self.act_names)}); got "
                f"{len(self.powers)} exponent arrays and {len(self.coefs)} coefficient arrays"
            )
        for i, (p, c) in enumerate(zip(self.powers, self.coefs, strict=True)):
            if p.ndim != 2 or p.shape[1] != k or c.shape != (p.shape[0],):
                raise ValueError(
                    f"polynomial {i}: powers {p.shape} and coefs {c.shape} do not fit "
                    f"{k} PCA components"
                )
        d = self.situation_index.shape[0]
        for nm, arr in (("scaler_mean", self.scaler_mean), ("scaler_scale", self.scaler_scale),
                        ("pca_mean", self.pca_mean)):
            if arr.shape != (d,):
                raise ValueError(f"{nm} has shape {arr.shape}; expected ({d},)")
        if self.components.shape[1] != d:
            raise ValueError(f"components has shape {self.components.shape}; expected (k, {d})")
        self._best = np.inf
        self._since = 0

    # ------------------------------------------------------------- construction
    @classmethod
    def from_learner(
        cls, learner: Any, *, name: str, error: Callable[[Any], float], **stopping: Any
    ) -> LearnedSkill:
        """Take the fitted arrays of a :class:`~sporadic.skills.pipeline.SkillLearner`.

        ``stopping``: the constructor's ``goal_error``, ``patience``, ``min_delta``, ``clip``
        and ``error_name`` (its defaults where not given).
        """
        learner._check_fitted()
        pca = learner.pca_
        return cls(
            name, error=error, situation_index=learner.situation_index_,
            scaler_mean=pca.mean, scaler_scale=pca.scale, pca_mean=pca.pca_mean,
            components=pca.components, powers=learner.powers_, coefs=learner.coefs_,
            act_names=learner.act_names_, obs_names=learner.obs_names_,
            action_kind=learner.action_kind_, z_range=learner.z_range_,
            action_range=learner.action_range_, **stopping,
        )

    # --------------------------------------------------------------- the law
    @property
    def n_act(self) -> int:
        """Number of actuators."""
        return len(self.act_names)

    @property
    def degrees(self) -> tuple[int, ...]:
        """Degree of each actuator's polynomial."""
        return tuple(int(p.sum(axis=1).max()) for p in self.powers)

    def transform(self, I: np.ndarray, O: np.ndarray) -> np.ndarray:  # noqa: E741
        """PCA coordinates of situations, (M, n_act), (M, n_obs) -> (M, k)."""
        I = np.atleast_2d(np.asarray(I, dtype=np.float64))  # noqa: E741
        O = np.atleast_2d(np.asarray(O, dtype=np.float64))  # noqa: E741
        if I.shape[1] != self.n_act or O.shape[1] != len(self.obs_names):
            raise ValueError(
                f"expected I with {self.n_act} and O with {len(self.obs_names)} columns; "
                f"got shapes {I.shape} and {O.shape}"
            )
        S = np.hstack([I, O])[:, self.situation_index]
        Z = ((S - self.scaler_mean) / self.scaler_scale - self.pca_mean) @ self.components.T
        if self.clip and self.z_range is not None:
            Z = np.clip(Z, self.z_range[0], self.z_range[1])
        return Z

    def action(self, I: np.ndarray, O: np.ndarray) -> np.ndarray:  # noqa: E741
        """The learned action ``A = f(PCA(I, O))`` per row, shape (M, n_act)."""
        Z = self.transform(I, O)
        A = np.column_stack(
            [polynomial_design(Z, p) @ c for p, c in zip(self.powers, self.coefs, strict=True)]
        )
        if self.clip and self.action_range is not None:
            A = np.clip(A, self.action_range[0], self.action_range[1])
        return A

    def command(self, I: np.ndarray, O: np.ndarray) -> np.ndarray:  # noqa: E741
        """Actuator commands per row: ``I + A`` (delta actions) or ``A``, shape (M, n_act)."""
        A = self.action(I, O)
        if self.action_kind == "delta":
            return np.atleast_2d(np.asarray(I, dtype=np.float64)) + A
        return A

    # ---------------------------------------------------------- skill protocol
    def error(self, obs: Any) -> float:
        """The skill's error ``e(obs)``."""
        return float(self._error(obs))

    def start(self, obs: Any) -> None:
        """Begin an execution from ``obs`` (resets the stopping rule)."""
        self._best = self.error(obs)
        self._since = 0

    def act(self, obs: Any, actuators: np.ndarray) -> np.ndarray:
        """The command for the current observation and actuator values, shape (n_act,)."""
        I = np.asarray(actuators, dtype=np.float64).reshape(1, -1)  # noqa: E741
        return self.command(I, _obs_vector(obs, self.obs_names).reshape(1, -1))[0]

    def done(self, obs: Any) -> bool:
        """True once the goal is reached or the error stopped improving (patience).

        Call once per control step after the step; it updates the stopping rule.
        """
        e = self.error(obs)
        if self.goal_error is not None and e <= self.goal_error:
            return True
        if e < self._best - self.min_delta:
            self._best = e
            self._since = 0
        else:
            self._since += 1
        return self._since >= self.patience

    def __repr__(self) -> str:
        return (
            f"LearnedSkill(name={self.name!r}, pca_dims={self.components.shape[0]}, "
            f"degrees={self.degrees}, action_kind={self.action_kind!r})"
        )

    # -------------------------------------------------------------------- I/O
    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the skill (without its error function's code) to ``path`` (``.npz``)."""
        meta = {
            "format": _FORMAT,
            "name": self.name,
            "action_kind": self.action_kind,
            "act_names": list(self.act_names),
            "obs_names": list(self.obs_names),
            "goal_error": self.goal_error,
            "patience": self.patience,
            "min_delta": self.min_delta,
            "clip": self.clip,
            "error_name": self.error_name,
            "degrees": list(self.degrees),
            "situation_columns": [
                (self.act_names + self.obs_names)[j] for j in self.situation_index
            ],
        }
        arrays = {
            "situation_index": self.situation_index,
            "scaler_mean": self.scaler_mean,
            "scaler_scale": self.scaler_scale,
            "pca_mean": self.pca_mean,
            "components": self.components,
        }
        if self.z_range is not None:
            arrays["z_range"] = self.z_range
        if self.action_range is not None:
            arrays["action_range"] = self.action_range
        for i, (p, c) in enumerate(zip(self.powers, self.coefs, strict=True)):
            arrays[f"powers_{i}"] = p
            arrays[f"coefs_{i}"] = c
        np.savez(path, meta=np.array(json.dumps(meta)), **arrays)

    @classmethod
    def load(
        cls, path: str | os.PathLike[str], *, error: Callable[[Any], float]
    ) -> LearnedSkill:
        """Read a skill written by :meth:`save`; ``error`` is its error function."""
        with np.load(path, allow_pickle=False) as f:
            if "meta" not in f.files:
                raise ValueError(f"{path} is not a learned-skill file (no 'meta' entry)")
            meta = json.loads(str(f["meta"]))
            if meta.get("format") != _FORMAT:
                raise ValueError(
                    f"{path} has format {meta.get('format')!r}; this version reads {_FORMAT!r}"
                )
            n_act = len(meta["act_names"])
            return cls(
                meta["name"], error=error,
                situation_index=f["situation_index"], scaler_mean=f["scaler_mean"],
                scaler_scale=f["scaler_scale"], pca_mean=f["pca_mean"],
                components=f["components"],
                powers=[f[f"powers_{i}"] for i in range(n_act)],
                coefs=[f[f"coefs_{i}"] for i in range(n_act)],
                act_names=meta["act_names"], obs_names=meta["obs_names"],
                action_kind=meta["action_kind"],
                z_range=f["z_range"] if "z_range" in f.files else None,
                action_range=f["action_range"] if "action_range" in f.files else None,
                goal_error=meta["goal_error"], patience=meta["patience"],
                min_delta=meta["min_delta"], clip=meta["clip"],
                error_name=meta["error_name"],
            )
