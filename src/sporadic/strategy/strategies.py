"""One strategy per drive, the choice by motivation, and the strategy layer as a whole.

Sec. 3.1: "the robot can learn a separate strategy for each drive. Depending on how big
the actual motivation is for every drive it has now a means to choose the right strategy
for the actual perception and drive state." :class:`DriveStrategies` solves one SMDP per
drive (same regions, skills, transitions and durations; that drive's rewards).
:class:`StrategyLayer` ties together the abstraction, the experience log, the model, the
strategies and the split/merge rules, and is what an agent uses; :func:`save_strategy`
and :func:`load_strategy` store it without pickle.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from sporadic._checks import check_id
from sporadic.strategy.abstraction import AbstractionEvent, NearestNeighbourAbstraction
from sporadic.strategy.adapt import SplitMergeRules
from sporadic.strategy.smdp import ExperienceLog, SMDPModel
from sporadic.strategy.value_iteration import STOPPING_RULES, VIResult, value_iteration

__all__ = [
    "CHOICE_RULES",
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "DriveStrategies",
    "StrategyLayer",
    "load_strategy",
    "save_strategy",
]

#: How :meth:`DriveStrategies.choose` turns motivations into a skill.
CHOICE_RULES = ("dominant", "weighted")

#: Name and version written into ``strategy.json`` by :func:`save_strategy`.
FORMAT_NAME = "sporadic.strategy"
FORMAT_VERSION = 1


class DriveStrategies:
    r"""A value function and greedy policy per drive, and the choice among them.

    For each drive ``d``, value iteration on the model with that drive's mean rewards::

        Q_d(s, b) = R_d(s, b) + γ^τ(s, b) Σ_s' T(s, b, s') V_d(s')

    Choice rules (``choice``), with motivations ``m_d`` (how unsatisfied drive ``d`` is):

    ``"dominant"`` (default; the paper's reading)
        follow the strategy of the most motivated drive: ``π_{d*}(s)`` with
        ``d* = argmax_d m_d`` (ties: the first drive).
    ``"weighted"``
        ``argmax_b Σ_d m_d Q_d(s, b)`` over the skills tried in ``s``: trades the drives
        off by motivation (ties: the lowest skill id).

    Either returns -1 in a region where no skill has been tried yet.

    Parameters
    ----------
    drive_names : sequence of str, default ("task", "energy")
        One name per drive, in the order of the reward columns.
    gamma : float, default 0.95
        Discount per unit of duration.
    tol : float, default 1e-6
        Tolerance of value iteration.
    stopping : {"span", "sup"}, default "sup"
        Stopping rule of value iteration; "sup" so that values are accurate in level,
        which the "weighted" rule and the merge rule compare.
    choice : {"dominant", "weighted"}, default "dominant"

    Attributes
    ----------
    results_ : list of VIResult
        One per drive.
    values_ : ndarray of shape (D, S)
    q_ : ndarray of shape (D, S, A)
        ``-inf`` for skills never tried in a region.
    policies_ : ndarray of shape (D, S)
        Greedy skill per drive, -1 where nothing was tried.
    """

    def __init__(
        self,
        drive_names: Sequence[str] = ("task", "energy"),
        *,
        gamma: float = 0.95,
        tol: float = 1e-6,
        stopping: str = "sup",
        choice: str = "dominant",
    ) -> None:
        self.drive_names = drive_names
        self.gamma = gamma
        self.tol = tol
        self.stopping = stopping
        self.choice = choice
        if isinstance(drive_names, str) or len(drive_names) < 1:
            raise ValueError(f"drive_names: expected a sequence of >= 1 names; got {drive_names!r}")
        if choice not in CHOICE_RULES:
            raise ValueError(f"choice: expected one of {CHOICE_RULES}; got {choice!r}")
        if stopping not in STOPPING_RULES:
            raise ValueError(f"stopping: expected one of {STOPPING_RULES}; got {stopping!r}")

    @property
    def n_drives(self) -> int:
        """Number of drives."""
        return len(self.drive_names)

    def fit(self, model: SMDPModel) -> DriveStrategies:
        """Solve the SMDP of every drive on the (built) model."""
        if not isinstance(model, SMDPModel):
            raise TypeError(f"model: expected an SMDPModel; got {type(model).__name__}")
        model._check_fitted()
        R = model.mean_reward_  # (S, A, D)
        if R.shape[2] != self.n_drives:
            raise ValueError(
                f"model has rewards for {R.shape[2]} drives but drive_names has "
                f"{self.n_drives}: {list(self.drive_names)}"
            )
        P, tau = model.transitions_, model.mean_duration_
        self.results_ = [
            value_iteration(
                P, R[:, :, d], tau, gamma=self.gamma, tol=self.tol, stopping=self.stopping
            )
            for d in range(self.n_drives)
        ]
        self._collect()
        return self

    def _collect(self) -> None:
        self.values_ = np.stack([r.values for r in self.results_])
        self.q_ = np.stack([r.q for r in self.results_])
        self.policies_ = np.stack([r.policy for r in self.results_])

    def _check_fitted(self) -> None:
        if not hasattr(self, "values_"):
            raise ValueError("these DriveStrategies are not fitted; call fit(model) first")

    def choose(self, region: int, motivations: Sequence[float] | np.ndarray) -> int:
        """The skill to run in ``region`` given the drives' motivations.

        Parameters
        ----------
        region : int
            Current region (``abstraction.region_of(obs)``).
        motivations : array_like of shape (D,)
            Motivation of each drive (>= 0; 1 - satisfaction in the world's drives).

        Returns
        -------
        int
            Skill id, or -1 if no skill has been tried in ``region``.
        """
        self._check_fitted()
        S = self.values_.shape[1]
        check_id("region", region, S, "region", lambda: (
            f"unknown region {region}; the strategies know {S} regions (0..{S - 1}); replan "
            "after the abstraction changed"))
        m = np.asarray(motivations, dtype=np.float64)
        if m.shape != (self.n_drives,) or not np.all(np.isfinite(m)) or m.min() < 0:
            raise ValueError(
                f"motivations: expected {self.n_drives} finite values >= 0 (one "
                f"per drive {list(self.drive_names)}); got {motivations!r}"
            )
        q = self.q_[:, region, :]  # (D, A)
        avail = np.isfinite(q[0])
        if not avail.any():
            return -1
        if self.choice == "dominant":
            return int(self.policies_[int(np.argmax(m)), region])
        score = np.where(avail, (m[:, None] * np.where(avail, q, 0.0)).sum(0), -np.inf)
        return int(np.argmax(score))


class StrategyLayer:
    """The strategy layer of one robot: regions, experience, model, per-drive strategies.

    Typical use by an agent::

        layer = StrategyLayer(NearestNeighbourAbstraction(scale), n_skills=2)
        layer.record(o_from, skill, o_to, rewards_per_drive, duration)
        layer.replan()
        skill = layer.choose(obs, motivations)
        layer.adapt()        # split/merge, then replan

    Parameters
    ----------
    abstraction : NearestNeighbourAbstraction
    n_skills : int
        Skills available at the start; :meth:`add_skill` adds more.
    drive_names : sequence of str, default ("task", "energy")
    gamma, tol, stopping, choice :
        Passed to :class:`DriveStrategies`.
    rules : SplitMergeRules, optional
        Default ``SplitMergeRules()``.
    extend_on_record : bool, default True
        :meth:`record` adds novel observations as prototypes (new regions).

    Attributes
    ----------
    log : ExperienceLog
    model : SMDPModel
    strategies : DriveStrategies
    """

    def __init__(
        self,
        abstraction: NearestNeighbourAbstraction,
        n_skills: int,
        drive_names: Sequence[str] = ("task", "energy"),
        *,
        gamma: float = 0.95,
        tol: float = 1e-6,
        stopping: str = "sup",
        choice: str = "dominant",
        rules: SplitMergeRules | None = None,
        extend_on_record: bool = True,
    ) -> None:
        if not isinstance(abstraction, NearestNeighbourAbstraction):
            raise TypeError(
                f"abstraction: expected a NearestNeighbourAbstraction; got "
                f"{type(abstraction).__name__}"
            )
        self.abstraction = abstraction
        self.strategies = DriveStrategies(
            drive_names, gamma=gamma, tol=tol, stopping=stopping, choice=choice
        )
        self.log = ExperienceLog(obs_dim=abstraction.dim, n_drives=self.strategies.n_drives)
        self.model = SMDPModel(n_actions=n_skills)
        self.rules = SplitMergeRules() if rules is None else rules
        self.extend_on_record = extend_on_record

    def record(
        self,
        obs_from: Sequence[float] | np.ndarray,
        skill: int,
        obs_to: Sequence[float] | np.ndarray,
        rewards: Sequence[float] | np.ndarray,
        duration: float,
        *,
        weight: float = 1.0,
        source: str = "own",
    ) -> None:
        """Log one skill execution (and extend the regions by novel observations)."""
        n_sk = getattr(self.model, "n_actions_", self.model.n_actions)
        check_id("skill", skill, n_sk, "skill", lambda: (
            f"skill {skill} does not exist; there are {n_sk} skills (0..{n_sk - 1}); call "
            "add_skill() first"))
        self.log.append(obs_from, skill, obs_to, rewards, duration, weight=weight, source=source)
        if self.extend_on_record:
            self.abstraction.extend(
                np.stack(
                    [np.asarray(obs_from, dtype=np.float64), np.asarray(obs_to, dtype=np.float64)]
                )
            )

    def add_skill(self) -> int:
        """Add a new skill; returns its id."""
        if hasattr(self.model, "counts_"):
            return self.model.add_action()
        self.model.n_actions += 1
        return self.model.n_actions - 1

    def replan(self) -> StrategyLayer:
        """Bring the model up to date (rebuilding it if the regions changed) and re-solve."""
        if hasattr(self.model, "counts_"):
            self.model.update()
        else:
            self.model.fit(self.log, self.abstraction)
        self.strategies.fit(self.model)
        return self

    def region_of(self, obs: np.ndarray) -> int | np.ndarray:
        """Region of one or many observations."""
        return self.abstraction.region_of(obs)

    def choose(self, obs: np.ndarray, motivations: Sequence[float] | np.ndarray) -> int:
        """Skill for observation ``obs`` given the motivations (-1: nothing tried there)."""
        if self.strategies_stale():
            self.replan()
        return self.strategies.choose(int(self.abstraction.region_of(obs)), motivations)

    def strategies_stale(self) -> bool:
        """True if the log, the regions or the skills changed since the last :meth:`replan`."""
        m = self.model
        if not hasattr(m, "counts_") or not hasattr(self.strategies, "values_"):
            return True
        return (
            m.abstraction_version_ != self.abstraction.version_
            or m._n_seen != len(self.log)
            or self.strategies.values_.shape[1] != m.n_states_
            or self.strategies.q_.shape[-1] != m.n_actions_  # a skill added, nothing credited
        )

    def adapt(self) -> list[AbstractionEvent]:
        """One round of splits then merges (each followed by a replan); returns the events."""
        self.replan()
        n0 = len(self.abstraction.events_)
        props = self.rules.propose_splits(
            self.model, self.strategies.values_, gamma=self.strategies.gamma
        )
        if props:
            self.rules.apply_splits(self.abstraction, props)
            self.replan()
        groups = self.rules.propose_merges(
            self.abstraction, self.strategies.policies_, self.strategies.values_
        )
        if groups:
            self.rules.apply_merges(self.abstraction, groups)
            self.replan()
        return self.abstraction.events_[n0:]


# ---------------------------------------------------------------------- persistence
def save_strategy(layer: StrategyLayer, path: str | os.PathLike) -> Path:
    """Save a :class:`StrategyLayer` to the directory ``path`` (created if needed).

    Format (version :data:`FORMAT_VERSION`), no pickle anywhere:

    ``strategy.json``
        ``{"format": "sporadic.strategy", "version": 1, "drive_names", "strategies"
        (hyperparameters and n_iter per drive), "rules" (hyperparameters),
        "abstraction" (hyperparameters, n_regions, version, the full event list),
        "extend_on_record", "fitted": {"model": bool, "strategies": bool}}``
    ``strategy.npz``
        arrays with prefixes ``abstraction/`` (scale, offset, prototypes, labels),
        ``log/`` (obs_from, action, obs_to, rewards, duration, weight, source),
        ``model/`` (weighted counts as CSR data/indices/indptr/shape, sums, regions),
        ``strategies/`` (values, q, policies, converged).

    Returns
    -------
    Path
        The directory.
    """
    d = Path(path)
    d.mkdir(parents=True, exist_ok=True)
    ab_meta, ab_arr = layer.abstraction.get_state()
    arrays = {f"abstraction/{k}": v for k, v in ab_arr.items()}
    arrays.update({f"log/{k}": v for k, v in layer.log.get_state().items()})
    model_fitted = hasattr(layer.model, "counts_")
    if model_fitted:
        arrays.update({f"model/{k}": v for k, v in layer.model.get_state().items()})
    st = layer.strategies
    strat_fitted = hasattr(st, "values_")
    if strat_fitted:
        arrays["strategies/values"] = st.values_
        arrays["strategies/q"] = st.q_
        arrays["strategies/policies"] = st.policies_
        arrays["strategies/converged"] = np.array([r.converged for r in st.results_])
        arrays["strategies/n_iter"] = np.array([r.n_iter for r in st.results_], dtype=np.int64)
    r = layer.rules
    meta = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "drive_names": list(st.drive_names),
        "strategies": {
            "gamma": st.gamma,
            "tol": st.tol,
            "stopping": st.stopping,
            "choice": st.choice,
        },
        "rules": dataclasses.asdict(r),
        "n_skills": int(layer.model.n_actions),
        "abstraction": ab_meta,
        "extend_on_record": layer.extend_on_record,
        "fitted": {"model": model_fitted, "strategies": strat_fitted},
    }
    tmp_npz, tmp_json = d / "strategy.npz.tmp", d / "strategy.json.tmp"
    with open(tmp_npz, "wb") as f:
        np.savez_compressed(f, **arrays)
    tmp_json.write_text(json.dumps(meta, indent=1))
    os.replace(tmp_npz, d / "strategy.npz")
    os.replace(tmp_json, d / "strategy.json")
    return d


def load_strategy(path: str | os.PathLike) -> StrategyLayer:
    """Load a :class:`StrategyLayer` saved by :func:`save_strategy`."""
    d = Path(path)
    jpath, npath = d / "strategy.json", d / "strategy.npz"
    if not jpath.is_file() or not npath.is_file():
        raise ValueError(
            f"path: {d} does not hold a saved strategy (strategy.json and "
            f"strategy.npz); save one with save_strategy(layer, path)"
        )
    meta = json.loads(jpath.read_text())
    if meta.get("format") != FORMAT_NAME:
        raise ValueError(f"{jpath}: format is {meta.get('format')!r}, expected {FORMAT_NAME!r}")
    if meta.get("version") != FORMAT_VERSION:
        raise ValueError(
            f"{jpath}: format version {meta.get('version')!r} is not supported; "
            f"this sporadic reads version {FORMAT_VERSION}"
        )
    with np.load(npath, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}

    def part(prefix: str) -> dict[str, np.ndarray]:
        return {k[len(prefix) + 1 :]: v for k, v in arrays.items() if k.startswith(prefix + "/")}

    ab = NearestNeighbourAbstraction.from_state(meta["abstraction"], part("abstraction"))
    s = meta["strategies"]
    layer = StrategyLayer(
        ab,
        int(meta["n_skills"]),
        meta["drive_names"],
        gamma=s["gamma"],
        tol=s["tol"],
        stopping=s["stopping"],
        choice=s["choice"],
        rules=SplitMergeRules(**meta["rules"]),
        extend_on_record=bool(meta["extend_on_record"]),
    )
    log_arr = part("log")
    if log_arr["obs_from"].shape[0]:
        layer.log = ExperienceLog.from_state(log_arr)
    if meta["fitted"]["model"]:
        layer.model = SMDPModel.from_state(part("model"), layer.log, ab)
    if meta["fitted"]["strategies"]:
        st = part("strategies")
        layer.strategies.results_ = [
            VIResult(
                values=st["values"][i],
                q=st["q"][i],
                policy=st["policies"][i],
                n_iter=int(st["n_iter"][i]),
                converged=bool(st["converged"][i]),
                dead_ends=~np.isfinite(st["q"][i]).any(axis=1),
            )
            for i in range(st["values"].shape[0])
        ]
        layer.strategies._collect()
    return layer
