"""Experience log and the SMDP model estimated from it (Sec. 3.1).

Executing skill ``b`` from an observation in region ``s'`` until the skill ends gives one
experience ``(o_from, b, o_to, rewards per drive, duration τ)``. The log keeps the raw
observations, so the model can always be rebuilt after the regions change: counts give
``T(s', b, s)``, and weighted means give the rewards per drive and the durations.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp

from sporadic._checks import check_id
from sporadic.strategy.abstraction import NearestNeighbourAbstraction

__all__ = ["SOURCES", "ExperienceLog", "SMDPModel"]

#: Where an experience came from: the robot's own execution, or credit from imitation.
SOURCES = ("own", "imitation")


class ExperienceLog:
    """Growable arrays of SMDP experiences ``(o_from, b, o_to, r, τ, w, source)``.

    Parameters
    ----------
    obs_dim : int
        Observation dimension ``d``.
    n_drives : int
        Number of drives ``D`` (one reward per drive per experience).

    Attributes
    ----------
    obs_from, obs_to : ndarray of shape (N, d)
    action : ndarray of shape (N,), int64
        Skill id.
    rewards : ndarray of shape (N, D)
        Reward per drive, accumulated over the skill's run.
    duration : ndarray of shape (N,)
        Run time of the skill (> 0), in the time unit of the discount.
    weight : ndarray of shape (N,)
        Weight of the experience in the model's counts (> 0); 1 for own experience.
    source : ndarray of shape (N,), int8
        Index into :data:`SOURCES`.

    Examples
    --------
    >>> log = ExperienceLog(obs_dim=2, n_drives=1)
    >>> log.append([0.0, 0.0], 1, [1.0, 0.0], [0.5], 2.0)
    >>> log.append([1.0, 0.0], 0, [1.0, 1.0], [0.0], 1.0, weight=0.5, source="imitation")
    >>> len(log), log.action.tolist(), log.source_mask("imitation").tolist()
    (2, [1, 0], [False, True])
    """

    def __init__(self, obs_dim: int, n_drives: int) -> None:
        for name, v in (("obs_dim", obs_dim), ("n_drives", n_drives)):
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1:
                raise ValueError(f"{name}: expected a positive int; got {v!r}")
        self.obs_dim = int(obs_dim)
        self.n_drives = int(n_drives)
        self._n = 0
        self._alloc(16)

    def _alloc(self, cap: int) -> None:
        d, D = self.obs_dim, self.n_drives
        new = {
            "obs_from": np.zeros((cap, d)),
            "obs_to": np.zeros((cap, d)),
            "action": np.zeros(cap, np.int64),
            "rewards": np.zeros((cap, D)),
            "duration": np.zeros(cap),
            "weight": np.zeros(cap),
            "source": np.zeros(cap, np.int8),
        }
        if hasattr(self, "_buf"):
            for k, v in self._buf.items():
                new[k][: self._n] = v[: self._n]
        self._buf = new

    def __len__(self) -> int:
        return self._n

    def __getattr__(self, name: str) -> np.ndarray:
        buf = self.__dict__.get("_buf")
        if buf is not None and name in buf:
            return buf[name][: self._n]
        raise AttributeError(name)

    def source_mask(self, source: str) -> np.ndarray:
        """Boolean mask (N,) of the experiences from ``source``."""
        return self.source == _source_code(source)

    def append(
        self,
        obs_from: Sequence[float] | np.ndarray,
        action: int,
        obs_to: Sequence[float] | np.ndarray,
        rewards: Sequence[float] | np.ndarray,
        duration: float,
        *,
        weight: float = 1.0,
        source: str = "own",
    ) -> None:
        """Log one experience (see the class attributes for the meaning of each field)."""
        self.extend(
            np.asarray(obs_from, dtype=np.float64)[None],
            np.asarray([action]),
            np.asarray(obs_to, dtype=np.float64)[None],
            np.asarray(rewards, dtype=np.float64).reshape(1, -1),
            np.asarray([duration], dtype=np.float64),
            weight=weight,
            source=source,
        )

    def extend(
        self,
        obs_from: np.ndarray,
        action: np.ndarray,
        obs_to: np.ndarray,
        rewards: np.ndarray,
        duration: np.ndarray,
        *,
        weight: float | np.ndarray = 1.0,
        source: str = "own",
    ) -> None:
        """Log ``n`` experiences; arrays of shapes (n, d), (n,), (n, d), (n, D), (n,)."""
        of = np.asarray(obs_from, dtype=np.float64)
        ot = np.asarray(obs_to, dtype=np.float64)
        n = of.shape[0] if of.ndim == 2 else -1
        d, D = self.obs_dim, self.n_drives
        for name, arr in (("obs_from", of), ("obs_to", ot)):
            if arr.shape != (n, d) or n < 0:
                raise ValueError(f"{name}: expected shape (n, {d}); got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name}: contains NaN or inf; observations must be finite")
        act = np.asarray(action)
        if act.shape != (n,) or not (
            act.size == 0
            or np.issubdtype(act.dtype, np.integer)
            or (act.size and np.all(np.mod(act, 1) == 0) and act.dtype != bool)
        ):
            raise ValueError(f"action: expected {n} integer skill ids; got {act!r}")
        act = act.astype(np.int64)
        if act.size and act.min() < 0:
            raise ValueError(f"action: skill ids must be >= 0; got {int(act.min())}")
        rew = np.asarray(rewards, dtype=np.float64)
        if rew.shape != (n, D):
            raise ValueError(f"rewards: expected shape (n, n_drives) = ({n}, {D}); got {rew.shape}")
        if np.isnan(rew).any():
            i, j = np.argwhere(np.isnan(rew))[0]
            raise ValueError(
                f"rewards: NaN reward for drive {j} in experience {i}; rewards "
                f"must be finite numbers"
            )
        if not np.all(np.isfinite(rew)):
            raise ValueError("rewards: infinite reward; rewards must be finite numbers")
        dur = np.asarray(duration, dtype=np.float64)
        if dur.shape != (n,) or not np.all(np.isfinite(dur)) or (dur.size and dur.min() <= 0):
            raise ValueError(f"duration: expected {n} finite durations > 0; got {dur!r}")
        w = np.broadcast_to(np.asarray(weight, dtype=np.float64), (n,))
        if not np.all(np.isfinite(w)) or (w.size and w.min() <= 0):
            raise ValueError(f"weight: expected finite weights > 0; got {weight!r}")
        code = _source_code(source)
        if self._n + n > self._buf["action"].shape[0]:
            self._alloc(max(2 * self._buf["action"].shape[0], self._n + n))
        sl = slice(self._n, self._n + n)
        b = self._buf
        b["obs_from"][sl], b["obs_to"][sl], b["action"][sl] = of, ot, act
        b["rewards"][sl], b["duration"][sl], b["weight"][sl], b["source"][sl] = rew, dur, w, code
        self._n += n

    def get_state(self) -> dict[str, np.ndarray]:
        """Arrays for :func:`sporadic.strategy.save_strategy`."""
        return {k: v[: self._n].copy() for k, v in self._buf.items()}

    @classmethod
    def from_state(cls, arrays: dict[str, np.ndarray]) -> ExperienceLog:
        """Inverse of :meth:`get_state` (validates the arrays like :meth:`extend`)."""
        of = np.asarray(arrays["obs_from"], dtype=np.float64)
        log = cls(obs_dim=of.shape[1], n_drives=np.asarray(arrays["rewards"]).shape[1])
        src = np.asarray(arrays["source"], dtype=np.int8)
        if src.shape != (of.shape[0],) or (
            src.size and not 0 <= src.min() <= src.max() < len(SOURCES)
        ):
            raise ValueError(f"source: expected {of.shape[0]} codes in 0..{len(SOURCES) - 1}")
        log.extend(
            of,
            arrays["action"],
            arrays["obs_to"],
            arrays["rewards"],
            arrays["duration"],
            weight=arrays["weight"],
        )
        log._buf["source"][: log._n] = src
        return log


def _source_code(source: str) -> int:
    if source not in SOURCES:
        raise ValueError(f"source: expected one of {SOURCES}; got {source!r}")
    return SOURCES.index(source)


class SMDPModel:
    r"""SMDP over abstract regions estimated from an :class:`ExperienceLog`.

    From weighted counts ``c(s', b, s) = Σ_i w_i [region(o_from_i) = s', b_i = b,
    region(o_to_i) = s]``:

        T(s', b, s) = c(s', b, s) / Σ_s c(s', b, s)
        R_d(s', b)  = Σ_i w_i r_{i,d} / Σ_i w_i,     τ(s', b) = Σ_i w_i τ_i / Σ_i w_i

    over the experiences of ``(s', b)``. Where ``(s', b)`` was never tried the row of
    ``T`` is all zero, the means are 0 and ``visits_`` is 0 (value iteration then treats
    the skill as unavailable there).

    Parameters
    ----------
    n_actions : int
        Number of skills when the model is created; :meth:`add_action` adds more.

    Attributes
    ----------
    n_states_ : int
        Number of regions of the abstraction at the last (re)build.
    n_actions_ : int
    counts_ : csr_array of shape (A*S, S)
        Weighted counts; row ``b*S + s'``.
    visits_ : ndarray of shape (S, A)
        Weighted number of experiences of each ``(s', b)``.
    mean_reward_ : ndarray of shape (S, A, D)
    mean_duration_ : ndarray of shape (S, A)
    regions_from_, regions_to_ : ndarray of shape (N,)
        Region of each logged experience's start and end.
    abstraction_version_ : int
        ``version_`` of the abstraction the model was built on.
    log_, abstraction_ :
        The log and abstraction the model reads (kept by reference).

    Examples
    --------
    >>> import numpy as np
    >>> ab = NearestNeighbourAbstraction(scale=[1.0], novelty_radius=0.5)
    >>> _ = ab.extend(np.array([[0.0], [1.0]]))
    >>> log = ExperienceLog(obs_dim=1, n_drives=1)
    >>> log.append([0.1], 0, [0.9], [1.0], 2.0)
    >>> log.append([0.0], 0, [0.1], [0.0], 1.0)
    >>> m = SMDPModel(n_actions=1).fit(log, ab)
    >>> m.transition(0).toarray().tolist(), m.mean_duration_.tolist()
    ([[0.5, 0.5], [0.0, 0.0]], [[1.5], [0.0]])
    """

    def __init__(self, n_actions: int) -> None:
        self.n_actions = n_actions

    # ------------------------------------------------------------------ building
    def fit(self, log: ExperienceLog, abstraction: NearestNeighbourAbstraction) -> SMDPModel:
        """(Re)build the whole model from the log under the abstraction's current regions."""
        if not isinstance(log, ExperienceLog):
            raise TypeError(f"log: expected an ExperienceLog; got {type(log).__name__}")
        if not isinstance(abstraction, NearestNeighbourAbstraction):
            raise TypeError(
                f"abstraction: expected a NearestNeighbourAbstraction; got "
                f"{type(abstraction).__name__}"
            )
        if log.obs_dim != abstraction.dim:
            raise ValueError(
                f"log.obs_dim is {log.obs_dim} but the abstraction's observations "
                f"have dimension {abstraction.dim}"
            )
        n_act = getattr(self, "n_actions_", None)
        if n_act is None:
            n_act = self.n_actions
            if isinstance(n_act, bool) or not isinstance(n_act, int | np.integer) or n_act < 1:
                raise ValueError(f"n_actions: expected a positive int; got {n_act!r}")
        self.n_actions_ = int(n_act)
        self.log_, self.abstraction_ = log, abstraction
        S, A, D = abstraction.n_regions_, self.n_actions_, log.n_drives
        self.n_states_ = S
        self.counts_ = sp.csr_array((A * S, S))
        self._wsum = np.zeros(S * A)
        self._rsum = np.zeros((S * A, D))
        self._tsum = np.zeros(S * A)
        self.regions_from_ = np.empty(0, np.int64)
        self.regions_to_ = np.empty(0, np.int64)
        self._n_seen = 0
        self.abstraction_version_ = abstraction.version_
        self._absorb()
        return self

    def _check_fitted(self) -> None:
        if not hasattr(self, "counts_"):
            raise ValueError("this SMDPModel is not built yet; call fit(log, abstraction) first")

    def update(self) -> SMDPModel:
        """Bring the model up to date with its log and abstraction.

        New log entries are added incrementally; if the abstraction changed since the
        model was built (its ``version_`` differs), the model is rebuilt from the log.
        """
        self._check_fitted()
        if self.abstraction_.version_ != self.abstraction_version_:
            return self.fit(self.log_, self.abstraction_)
        self._absorb()
        return self

    def _absorb(self) -> None:
        """Add log entries ``_n_seen:`` to the sums (regions unchanged)."""
        log = self.log_
        N = len(log)
        if N == self._n_seen:
            return
        sl = slice(self._n_seen, N)
        act = log.action[sl]
        if act.size and act.max() >= self.n_actions_:
            i = self._n_seen + int(np.argmax(act >= self.n_actions_))
            raise ValueError(
                f"experience {i} uses skill {int(log.action[i])} but the model has "
                f"{self.n_actions_} skills (0..{self.n_actions_ - 1}); call add_action() "
                f"for a new skill before logging it"
            )
        if self.abstraction_.n_prototypes_ == 0:
            raise ValueError(
                "the abstraction has no prototypes; extend it with the logged "
                "observations before building the model"
            )
        S, A = self.n_states_, self.n_actions_
        sf = np.asarray(self.abstraction_.region_of(log.obs_from[sl]), dtype=np.int64)
        st = np.asarray(self.abstraction_.region_of(log.obs_to[sl]), dtype=np.int64)
        w = log.weight[sl]
        row = act * S + sf
        self.counts_ = sp.csr_array(self.counts_ + sp.csr_array((w, (row, st)), shape=(A * S, S)))
        flat = sf * A + act
        self._wsum += np.bincount(flat, weights=w, minlength=S * A)
        self._tsum += np.bincount(flat, weights=w * log.duration[sl], minlength=S * A)
        for d in range(log.n_drives):
            self._rsum[:, d] += np.bincount(flat, weights=w * log.rewards[sl, d], minlength=S * A)
        self.regions_from_ = np.r_[self.regions_from_, sf]
        self.regions_to_ = np.r_[self.regions_to_, st]
        self._n_seen = N
        self._P = None

    def add_action(self) -> int:
        """Add a skill (e.g. one just learned); returns its id. It starts untried everywhere."""
        self._check_fitted()
        S, A = self.n_states_, self.n_actions_
        self.counts_ = sp.csr_array(sp.vstack([self.counts_, sp.csr_array((S, S))], format="csr"))
        D = self._rsum.shape[1]
        self._wsum = np.c_[self._wsum.reshape(S, A), np.zeros(S)].ravel()
        self._tsum = np.c_[self._tsum.reshape(S, A), np.zeros(S)].ravel()
        self._rsum = np.concatenate(
            [self._rsum.reshape(S, A, D), np.zeros((S, 1, D))], axis=1
        ).reshape(S * (A + 1), D)
        self.n_actions_ = A + 1
        self._P = None
        return A

    def credit(
        self,
        s_from: int,
        action: int,
        s_to: int,
        *,
        rewards: Sequence[float] | np.ndarray,
        duration: float,
        weight: float = 1.0,
    ) -> None:
        """Credit an externally given transition ``⟨s', b, s⟩`` (e.g. understood by imitation).

        It is logged as an experience of source ``"imitation"`` between the regions'
        representative prototypes (:meth:`NearestNeighbourAbstraction.representative`), so
        it follows its regions through later splits and merges. When the observations at
        both ends are known, log them directly with ``log.append(..., source="imitation")``
        instead; that is more precise.

        Parameters
        ----------
        s_from, s_to : int
            Regions at the start and the end.
        action : int
            Skill id.
        rewards : array_like of shape (D,)
            Reward per drive credited to the transition.
        duration : float
            Its duration (> 0).
        weight : float, default 1
            Weight in the counts relative to one own experience.
        """
        self._check_fitted()
        self.update()
        ab = self.abstraction_
        n = ab.n_regions_
        for name, r in (("s_from", s_from), ("s_to", s_to)):
            check_id(name, r, n, "region", lambda r=r: (
                f"unknown region {r}; there are {n} regions (0..{n - 1})"))
        self._check_action(action)
        self.log_.append(
            ab.representative(int(s_from)),
            int(action),
            ab.representative(int(s_to)),
            rewards,
            duration,
            weight=weight,
            source="imitation",
        )
        self.update()

    def _check_action(self, action: object) -> int:
        n = self.n_actions_
        return check_id("action", action, n, "skill", lambda: (
            f"skill {action} does not exist; the model has {n} skills (0..{n - 1}); call "
            "add_action() to add one"))

    # ------------------------------------------------------------------ estimates
    @property
    def visits_(self) -> np.ndarray:
        """Weighted visits of each (region, skill), shape (S, A)."""
        self._check_fitted()
        return self._wsum.reshape(self.n_states_, self.n_actions_).copy()

    @property
    def mean_duration_(self) -> np.ndarray:
        """Mean duration of each (region, skill), 0 where untried; shape (S, A)."""
        self._check_fitted()
        w = self._wsum
        m = np.divide(self._tsum, w, out=np.zeros_like(w), where=w > 0)
        return m.reshape(self.n_states_, self.n_actions_)

    @property
    def mean_reward_(self) -> np.ndarray:
        """Mean reward per drive, 0 where untried; shape (S, A, D)."""
        self._check_fitted()
        w = self._wsum[:, None]
        m = np.divide(self._rsum, w, out=np.zeros_like(self._rsum), where=w > 0)
        return m.reshape(self.n_states_, self.n_actions_, -1)

    @property
    def transitions_(self) -> sp.csr_array:
        """Row-normalised stacked transitions ``T``, shape (A*S, S), row ``b*S + s'``."""
        self._check_fitted()
        if getattr(self, "_P", None) is None:
            sums = self.counts_ @ np.ones(self.n_states_)
            inv = np.divide(1.0, sums, out=np.zeros_like(sums), where=sums > 0)
            self._P = sp.csr_array(sp.diags_array(inv) @ self.counts_)
        return self._P

    def transition(self, action: int) -> sp.csr_array:
        """``T(s', b, s)`` of skill ``b = action``, a CSR array of shape (S, S).

        Rows of regions where the skill was never tried are all zero.
        """
        self._check_fitted()
        b = self._check_action(action)
        S = self.n_states_
        return sp.csr_array(self.transitions_[b * S : (b + 1) * S])

    # ------------------------------------------------------------------ persistence
    def get_state(self) -> dict[str, np.ndarray]:
        """Arrays for :func:`sporadic.strategy.save_strategy`."""
        self._check_fitted()
        c = self.counts_
        return {
            "counts_data": c.data.copy(),
            "counts_indices": c.indices.copy(),
            "counts_indptr": c.indptr.copy(),
            "counts_shape": np.asarray(c.shape, dtype=np.int64),
            "wsum": self._wsum.copy(),
            "rsum": self._rsum.copy(),
            "tsum": self._tsum.copy(),
            "regions_from": self.regions_from_.copy(),
            "regions_to": self.regions_to_.copy(),
            "meta": np.asarray(
                [
                    self.n_actions,
                    self.n_actions_,
                    self.n_states_,
                    self._n_seen,
                    self.abstraction_version_,
                ],
                dtype=np.int64,
            ),
        }

    @classmethod
    def from_state(
        cls,
        arrays: dict[str, np.ndarray],
        log: ExperienceLog,
        abstraction: NearestNeighbourAbstraction,
    ) -> SMDPModel:
        """Inverse of :meth:`get_state`, re-attached to its log and abstraction."""
        n_actions, n_act, S, n_seen, version = (int(x) for x in arrays["meta"])
        m = cls(n_actions=n_actions)
        m.n_actions_, m.n_states_, m._n_seen, m.abstraction_version_ = n_act, S, n_seen, version
        m.log_, m.abstraction_ = log, abstraction
        m.counts_ = sp.csr_array(
            (arrays["counts_data"], arrays["counts_indices"], arrays["counts_indptr"]),
            shape=tuple(int(x) for x in arrays["counts_shape"]),
        )
        m._wsum = np.asarray(arrays["wsum"], dtype=np.float64)
        m._rsum = np.asarray(arrays["rsum"], dtype=np.float64).reshape(S * n_act, -1)
        m._tsum = np.asarray(arrays["tsum"], dtype=np.float64)
        m.regions_from_ = np.asarray(arrays["regions_from"], dtype=np.int64)
        m.regions_to_ = np.asarray(arrays["regions_to"], dtype=np.int64)
        m._P = None
        return m
