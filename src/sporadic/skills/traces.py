"""Exploration traces of the skill layer (paper Sec. 3.2), stored HMM style.

A trace is ``T = (A, [(I_0, O_0), ..., (I_{t-1}, O_{t-1})])``: one random action ``A``
(a change of the actuator values, held for the whole trace) and the actuator values ``I``
and perceptions ``O`` recorded while it was held. Many traces are kept as one array per
quantity plus ``lengths`` (as hmmlearn keeps several sequences), never as ragged lists.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sporadic._arrays import Size

__all__ = ["ACTION_KINDS", "Trace", "Traces", "make_traces"]

#: How a trace's action ``A`` turns into the actuator command held during the trace:
#: ``"delta"`` -- command = ``I_0 + A`` (the paper's "change of the actuator values");
#: ``"setpoint"`` -- command = ``A``.
ACTION_KINDS = ("delta", "setpoint")

_FORMAT = "sporadic.traces/1"


@dataclass(frozen=True)
class Trace:
    """One trace, as views into the arrays of a :class:`Traces`.

    Attributes
    ----------
    A : ndarray of shape (n_act,)
        The action held during the trace.
    I : ndarray of shape (t, n_act)
        Actuator values ``I_0 .. I_{t-1}``.
    O : ndarray of shape (t, n_obs)
        Perceptions ``O_0 .. O_{t-1}``.
    """

    A: np.ndarray
    I: np.ndarray  # noqa: E741 -- the paper's name
    O: np.ndarray  # noqa: E741 -- the paper's name

    def __len__(self) -> int:
        return int(self.I.shape[0])


def _as_float_array(x: Any, name: str, ndim: int) -> np.ndarray:
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a numeric array; got {type(x).__name__}") from exc
    if arr.ndim != ndim:
        raise ValueError(
            f"{name} must be {ndim}-dimensional; got an array of shape {arr.shape}"
        )
    return arr


class Traces:
    """Many exploration traces as flat arrays plus ``lengths``.

    Parameters
    ----------
    A : array-like of shape (N, n_act)
        One action per trace (see ``action_kind``).
    I : array-like of shape (sum(lengths), n_act)
        Actuator values of all traces, concatenated in trace order.
    O : array-like of shape (sum(lengths), n_obs)
        Perceptions of all traces, concatenated in trace order.
    lengths : array-like of int, shape (N,)
        Number of steps of each trace; every entry at least 1.
    act_names, obs_names : sequence of str, optional
        Column names of ``I``/``A`` and of ``O`` (e.g. ``ACTUATOR_NAMES`` and
        ``OBS_FIELDS`` of :mod:`sporadic.world`); default ``a0, a1, ...`` and ``o0, ...``.
    action_kind : {"delta", "setpoint"}
        Meaning of ``A``: the command held during the trace is ``I_0 + A`` ("delta",
        the paper's change of actuator values) or ``A`` itself ("setpoint").

    Raises
    ------
    ValueError
        On no traces, mismatched shapes, lengths below 1 or not summing to the number of
        rows, or NaN/inf anywhere.

    Examples
    --------
    >>> import numpy as np
    >>> tr = Traces(A=[[0.1, 0.0], [0.0, -0.2]], I=np.zeros((5, 2)),
    ...             O=np.arange(15.0).reshape(5, 3), lengths=[2, 3])
    >>> len(tr), tr.n_act, tr.n_obs
    (2, 2, 3)
    >>> tr[1].O[:, 0]
    array([ 6.,  9., 12.])
    >>> tr.ends()[:, 0]
    array([ 3., 12.])
    """

    def __init__(
        self,
        A: Any,
        I: Any,  # noqa: E741 -- the paper's name
        O: Any,  # noqa: E741 -- the paper's name
        lengths: Any,
        *,
        act_names: Sequence[str] | None = None,
        obs_names: Sequence[str] | None = None,
        action_kind: str = "delta",
    ) -> None:
        A = _as_float_array(A, "A", 2)
        I = _as_float_array(I, "I", 2)  # noqa: E741
        O = _as_float_array(O, "O", 2)  # noqa: E741
        lengths_arr = np.asarray(lengths)
        if lengths_arr.ndim != 1:
            raise ValueError(f"lengths must be 1-dimensional; got shape {lengths_arr.shape}")
        if lengths_arr.size and not np.issubdtype(lengths_arr.dtype, np.integer):
            if not np.all(np.isfinite(lengths_arr)) or np.any(
                lengths_arr != np.round(lengths_arr)
            ):
                raise ValueError("lengths must hold whole numbers of steps")
        lengths_arr = lengths_arr.astype(np.int64)
        n = lengths_arr.shape[0]
        if n == 0:
            raise ValueError(
                "Traces got no traces (lengths is empty); record at least one trace"
            )
        if A.shape[0] != n:
            raise ValueError(
                f"A has {A.shape[0]} rows but lengths has {n} traces; one action per trace"
            )
        if np.any(lengths_arr < 1):
            bad = int(np.flatnonzero(lengths_arr < 1)[0])
            raise ValueError(
                f"lengths[{bad}] = {lengths_arr[bad]}; every trace needs at least 1 step"
            )
        total = int(lengths_arr.sum())
        if I.shape[0] != total or O.shape[0] != total:
            raise ValueError(
                f"I has {I.shape[0]} rows and O has {O.shape[0]} rows, but sum(lengths) = "
                f"{total}; concatenate the steps of all traces in trace order"
            )
        if I.shape[1] != A.shape[1]:
            raise ValueError(
                f"A has {A.shape[1]} actuator columns but I has {I.shape[1]}; both are "
                "indexed by actuator"
            )
        for name, arr in (("A", A), ("I", I), ("O", O)):
            if not np.all(np.isfinite(arr)):
                row = int(np.flatnonzero(~np.all(np.isfinite(arr), axis=1))[0])
                raise ValueError(
                    f"{name} contains NaN or inf (first in row {row}); drop or repair that "
                    "trace before building Traces"
                )
        if action_kind not in ACTION_KINDS:
            raise ValueError(f"action_kind must be one of {ACTION_KINDS}; got {action_kind!r}")
        self.A = A
        self.I = I
        self.O = O
        self.lengths = lengths_arr
        self.action_kind = action_kind
        self.act_names = self._names(act_names, A.shape[1], "a", "act_names")
        self.obs_names = self._names(obs_names, O.shape[1], "o", "obs_names")
        self.offsets = np.concatenate([[0], np.cumsum(lengths_arr)])

    @staticmethod
    def _names(names: Sequence[str] | None, k: int, prefix: str, arg: str) -> tuple[str, ...]:
        if names is None:
            return tuple(f"{prefix}{j}" for j in range(k))
        names = tuple(str(s) for s in names)
        if len(names) != k:
            raise ValueError(f"{arg} has {len(names)} names for {k} columns")
        if len(set(names)) != k:
            raise ValueError(f"{arg} has duplicate names: {names}")
        return names

    # ------------------------------------------------------------------ views
    n_traces = Size("lengths", 0, "Number of traces ``N``.")
    n_act = Size("A", 1, "Number of actuators.")
    n_obs = Size("O", 1, "Number of perception dimensions.")

    def __len__(self) -> int:
        return self.n_traces

    def __repr__(self) -> str:
        return (
            f"Traces(n_traces={self.n_traces}, n_steps={int(self.offsets[-1])}, "
            f"n_act={self.n_act}, n_obs={self.n_obs}, action_kind={self.action_kind!r})"
        )

    def trace(self, k: int) -> Trace:
        """Trace ``k`` as views (no copy)."""
        k = int(k)
        if not -self.n_traces <= k < self.n_traces:
            raise IndexError(f"trace index {k} out of range for {self.n_traces} traces")
        k %= self.n_traces
        a, b = self.offsets[k], self.offsets[k + 1]
        return Trace(A=self.A[k], I=self.I[a:b], O=self.O[a:b])

    def __getitem__(self, key: Any) -> Trace | Traces:
        """``tr[k]`` is one :class:`Trace`; a slice, index array or mask gives ``Traces``."""
        if isinstance(key, (int, np.integer)):
            return self.trace(int(key))
        idx = np.arange(self.n_traces)[key]
        return self.subset(np.atleast_1d(idx))

    def __iter__(self):  # noqa: D105
        for k in range(self.n_traces):
            yield self.trace(k)

    def trace_ids(self) -> np.ndarray:
        """Trace index of every step, shape (sum(lengths),)."""
        return np.repeat(np.arange(self.n_traces), self.lengths)

    def subset(self, idx: Any) -> Traces:
        """The traces ``idx`` (integer indices, in that order) as new ``Traces``."""
        idx = np.asarray(idx, dtype=np.int64)
        if idx.ndim != 1:
            raise ValueError(f"idx must be 1-dimensional; got shape {idx.shape}")
        lengths = self.lengths[idx]
        rows = _segment_rows(self.offsets[idx], lengths)
        return Traces(
            self.A[idx], self.I[rows], self.O[rows], lengths,
            act_names=self.act_names, obs_names=self.obs_names, action_kind=self.action_kind,
        )

    def truncate(self, new_lengths: Any) -> Traces:
        """Keep the first ``new_lengths[k]`` steps of each trace ``k``."""
        new_lengths = np.asarray(new_lengths, dtype=np.int64)
        if new_lengths.shape != self.lengths.shape:
            raise ValueError(
                f"new_lengths has shape {new_lengths.shape}; expected {self.lengths.shape}"
            )
        if np.any(new_lengths < 1) or np.any(new_lengths > self.lengths):
            raise ValueError("new_lengths must lie in [1, lengths] for every trace")
        rows = _segment_rows(self.offsets[:-1], new_lengths)
        return Traces(
            self.A, self.I[rows], self.O[rows], new_lengths,
            act_names=self.act_names, obs_names=self.obs_names, action_kind=self.action_kind,
        )

    def starts(self) -> tuple[np.ndarray, np.ndarray]:
        """``(I_0, O_0)`` of every trace: arrays of shape (N, n_act) and (N, n_obs)."""
        first = self.offsets[:-1]
        return self.I[first], self.O[first]

    def ends(self) -> np.ndarray:
        """``O_{t-1}``, the last perception of every trace, shape (N, n_obs)."""
        return self.O[self.offsets[1:] - 1]

    def commands(self) -> np.ndarray:
        """The actuator command held during each trace, shape (N, n_act)."""
        if self.action_kind == "delta":
            return self.starts()[0] + self.A
        return self.A.copy()

    # ------------------------------------------------------------ combining
    @classmethod
    def concatenate(cls, parts: Sequence[Traces]) -> Traces:
        """Join several ``Traces`` with the same columns and action kind."""
        parts = list(parts)
        if not parts:
            raise ValueError("concatenate needs at least one Traces")
        ref = parts[0]
        for p in parts[1:]:
            if (p.act_names, p.obs_names, p.action_kind) != (
                ref.act_names, ref.obs_names, ref.action_kind
            ):
                raise ValueError(
                    "all Traces must share act_names, obs_names and action_kind to be joined"
                )
        return cls(
            np.concatenate([p.A for p in parts]),
            np.concatenate([p.I for p in parts]),
            np.concatenate([p.O for p in parts]),
            np.concatenate([p.lengths for p in parts]),
            act_names=ref.act_names, obs_names=ref.obs_names, action_kind=ref.action_kind,
        )

    @classmethod
    def from_list(
        cls, traces: Sequence[tuple[Any, Any, Any]], **kwargs: Any
    ) -> Traces:
        """Build from a list of ``(A, I, O)`` tuples (one per trace)."""
        traces = list(traces)
        if not traces:
            raise ValueError("Traces.from_list got no traces; record at least one trace")
        A = np.stack([np.asarray(t[0], dtype=np.float64) for t in traces])
        Is = [np.atleast_2d(np.asarray(t[1], dtype=np.float64)) for t in traces]
        Os = [np.atleast_2d(np.asarray(t[2], dtype=np.float64)) for t in traces]
        for k, (i_, o_) in enumerate(zip(Is, Os, strict=True)):
            if i_.shape[0] != o_.shape[0]:
                raise ValueError(
                    f"trace {k}: I has {i_.shape[0]} steps but O has {o_.shape[0]}"
                )
        lengths = np.array([i_.shape[0] for i_ in Is], dtype=np.int64)
        return cls(A, np.concatenate(Is), np.concatenate(Os), lengths, **kwargs)

    # ------------------------------------------------------------------- I/O
    def save(self, path: str | os.PathLike[str]) -> None:
        """Write to an ``.npz`` file (arrays plus a JSON header; no pickling).

        The file holds ``A``, ``I``, ``O``, ``lengths`` and ``meta``, a JSON string with
        ``format`` (``"sporadic.traces/1"``), ``act_names``, ``obs_names`` and
        ``action_kind``.
        """
        meta = {
            "format": _FORMAT,
            "act_names": list(self.act_names),
            "obs_names": list(self.obs_names),
            "action_kind": self.action_kind,
        }
        np.savez(
            path, A=self.A, I=self.I, O=self.O, lengths=self.lengths,
            meta=np.array(json.dumps(meta)),
        )

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Traces:
        """Read a file written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as f:
            missing = {"A", "I", "O", "lengths", "meta"} - set(f.files)
            if missing:
                raise ValueError(f"{path} is not a Traces file: missing {sorted(missing)}")
            meta = json.loads(str(f["meta"]))
            if meta.get("format") != _FORMAT:
                raise ValueError(
                    f"{path} has format {meta.get('format')!r}; this version reads {_FORMAT!r}"
                )
            return cls(
                f["A"], f["I"], f["O"], f["lengths"],
                act_names=meta["act_names"], obs_names=meta["obs_names"],
                action_kind=meta["action_kind"],
            )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Traces):
            return NotImplemented
        return (
            (self.act_names, self.obs_names, self.action_kind)
            == (other.act_names, other.obs_names, other.action_kind)
            and np.array_equal(self.lengths, other.lengths)
            and np.array_equal(self.A, other.A)
            and np.array_equal(self.I, other.I)
            and np.array_equal(self.O, other.O)
        )

    __hash__ = None  # type: ignore[assignment]


def _segment_rows(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Row indices ``starts[k] .. starts[k] + lengths[k] - 1`` for all k, concatenated."""
    total = int(lengths.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    seg_start = np.cumsum(lengths) - lengths
    within = np.arange(total) - np.repeat(seg_start, lengths)
    return np.repeat(starts, lengths) + within


def make_traces(
    n_traces: int,
    *,
    law: Any,
    n_act: int = 4,
    n_obs: int = 6,
    latent_dim: int | None = None,
    min_length: int = 5,
    max_length: int = 40,
    good_fraction: float = 0.6,
    action_noise: float = 0.0,
    obs_noise: float = 0.0,
    rng: int | np.random.Generator | None = None,
) -> tuple[Traces, np.ndarray]:
    """Synthetic traces with a known good action law, for tests and benchmarks.

    Situations ``s = (I_0, O_0)`` (``n_act + n_obs`` numbers) are drawn standard normal,
    or, with ``latent_dim = k``, as ``s = u W`` from ``k`` standard-normal latents ``u``
    through a fixed random matrix ``W`` (so ``s`` has rank ``k``). A fraction
    ``good_fraction`` of the traces takes the good action ``A = law(s) + noise``; their
    error first falls and then rises again, with its minimum at a random inner step.
    The other traces take a random action and their error only rises, so the pipeline
    must drop them. Perceptions drift linearly with the action during a trace.

    Parameters
    ----------
    n_traces : int
        Number of traces ``N``.
    law : callable
        ``law(S) -> ndarray of shape (M, n_act)`` for situations ``S`` of shape
        ``(M, n_act + n_obs)``; the oracle a learner should recover.
    n_act, n_obs : int
        Numbers of actuators and perception dimensions.
    latent_dim : int, optional
        Rank of the situations (see above); ``None`` for full rank.
    min_length, max_length : int
        Trace lengths are uniform on ``[min_length, max_length]``.
    good_fraction : float
        Fraction of traces that follow the law and improve their error.
    action_noise, obs_noise : float
        Standard deviations of Gaussian noise on the good actions and on ``O``.
    rng : int, Generator or None
        Seed or generator.

    Returns
    -------
    traces : Traces
        With ``action_kind="delta"``.
    errors : ndarray of shape (sum(lengths),)
        The error ``e(O_i)`` of every step, aligned with ``traces.O``.
    """
    gen = np.random.default_rng(rng)
    if n_traces < 1:
        raise ValueError(f"n_traces must be at least 1; got {n_traces}")
    if not 2 <= min_length <= max_length:
        raise ValueError(
            f"need 2 <= min_length <= max_length; got {min_length}, {max_length}"
        )
    d = n_act + n_obs
    if latent_dim is None:
        S = gen.standard_normal((n_traces, d))
    else:
        W = np.random.default_rng(12345).standard_normal((latent_dim, d))
        S = gen.standard_normal((n_traces, latent_dim)) @ W
    I0, O0 = S[:, :n_act], S[:, n_act:]
    good = gen.random(n_traces) < good_fraction
    A = np.asarray(law(S), dtype=np.float64).reshape(n_traces, n_act)
    A = A + action_noise * gen.standard_normal(A.shape)
    A[~good] = gen.uniform(-2.0, 2.0, size=(int((~good).sum()), n_act))
    lengths = gen.integers(min_length, max_length + 1, size=n_traces)
    total = int(lengths.sum())
    tid = np.repeat(np.arange(n_traces), lengths)
    step = np.arange(total) - np.repeat(np.cumsum(lengths) - lengths, lengths)
    frac = step / np.repeat(lengths - 1, lengths)
    drift = np.zeros((n_act, n_obs))
    drift[np.arange(min(n_act, n_obs)), np.arange(min(n_act, n_obs))] = 0.1
    obs = O0[tid] + (frac[:, None] * (A[tid] @ drift))
    obs = obs + obs_noise * gen.standard_normal(obs.shape)
    act = I0[tid] + np.minimum(frac, 0.2)[:, None] / 0.2 * A[tid]  # actuators settle
    e0 = 1.0 + gen.random(n_traces)
    best = gen.uniform(0.25, 0.95, size=n_traces)
    depth = 0.2 + 0.6 * gen.random(n_traces)
    width = np.maximum(best, 1.0 - best)
    errors = np.where(
        good[tid],
        e0[tid] - depth[tid] * (1.0 - ((frac - best[tid]) / width[tid]) ** 2),
        e0[tid] + 0.5 * frac,
    )
    errors[step == 0] = e0
    traces = Traces(A, act, obs, lengths, action_kind="delta")
    return traces, errors
