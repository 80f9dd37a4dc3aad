"""The agent's records: every control step of every run, and the runs, as arrays.

:class:`StepLog` keeps, per control step, the acting skill, the error of every skill before
and after the step and the full observations; a skill's
:class:`~sporadic.skills.VoteModel` is fitted on its own error changes
(:func:`delta_errors`) and, for the ratio votes, on the changes of its error while other
skills acted (:func:`null_delta_errors`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from sporadic.strategy.rules import CHOICE_KINDS, END_REASONS
from sporadic.world import DRIVE_NAMES
from sporadic.world.perception import OBS_ALL_FIELDS


class StepLog:
    """Per control step: run index, skill, every skill's error before/after, observations."""

    def __init__(self) -> None:
        self.run: list[int] = []
        self.skill: list[int] = []
        self.err0: list[np.ndarray] = []
        self.err1: list[np.ndarray] = []
        self.obs0: list[np.ndarray] = []
        self.obs1: list[np.ndarray] = []

    def __len__(self) -> int:
        return len(self.run)

    def append(self, run: int, skill: int, err0: np.ndarray, err1: np.ndarray,
               obs0: np.ndarray, obs1: np.ndarray) -> None:
        """Record one step."""
        self.run.append(run)
        self.skill.append(skill)
        self.err0.append(err0)
        self.err1.append(err1)
        self.obs0.append(obs0)
        self.obs1.append(obs1)

    def truncate(self, n: int) -> None:
        """Forget every step after the first ``n``."""
        for rec in (self.run, self.skill, self.err0, self.err1, self.obs0, self.obs1):
            del rec[n:]

    def arrays(self, n_skills: int) -> dict[str, np.ndarray]:
        """The steps as arrays (see :meth:`sporadic.strategy.Agent.step_arrays`)."""

        def pad(rows: list[np.ndarray]) -> np.ndarray:
            out = np.full((len(rows), n_skills), np.nan)
            for k, r in enumerate(rows):
                out[k, : r.size] = r
            return out

        nf = len(OBS_ALL_FIELDS)
        return {
            "run": np.asarray(self.run, dtype=np.int64),
            "skill": np.asarray(self.skill, dtype=np.int64),
            "error_before": pad(self.err0),
            "error_after": pad(self.err1),
            "obs_before": np.asarray(self.obs0, dtype=np.float64).reshape(-1, nf),
            "obs_after": np.asarray(self.obs1, dtype=np.float64).reshape(-1, nf),
        }


def delta_errors(a: dict[str, np.ndarray], b: int) -> np.ndarray:
    """Per-step changes of skill ``b``'s error while it acted (``a``: step arrays)."""
    m = a["skill"] == b
    return a["error_after"][m, b] - a["error_before"][m, b]


def null_delta_errors(a: dict[str, np.ndarray], b: int) -> np.ndarray:
    """Per-step changes of skill ``b``'s error while other skills acted."""
    m = (a["skill"] != b) & np.isfinite(a["error_before"][:, b])
    return a["error_after"][m, b] - a["error_before"][m, b]


def error_traces(a: dict[str, np.ndarray], b: int) -> tuple[np.ndarray, np.ndarray]:
    """Skill ``b``'s error over each of its own runs, concatenated, and their lengths."""
    errs, lengths = [], []
    mine = a["skill"] == b
    for r in np.unique(a["run"][mine]):
        m = a["run"] == r
        errs.append(np.r_[a["error_before"][m, b][:1], a["error_after"][m, b]])
        lengths.append(errs[-1].size)
    if not errs:
        return np.empty(0), np.empty(0, dtype=np.int64)
    return np.concatenate(errs), np.asarray(lengths, dtype=np.int64)


def run_arrays(runs: Sequence[Any]) -> dict[str, np.ndarray]:
    """Skill runs (:class:`~sporadic.strategy.SkillRun`) as arrays.

    ``skill, region_from, region_to, duration, n_steps, t_start`` (N,), ``rewards``
    (N, n_drives), ``end`` (N,) index into :data:`END_REASONS`, ``chosen`` (N,) index
    into :data:`CHOICE_KINDS`.
    """
    R = runs
    return {
        "skill": np.array([r.skill for r in R], dtype=np.int64),
        "region_from": np.array([r.region_from for r in R], dtype=np.int64),
        "region_to": np.array([r.region_to for r in R], dtype=np.int64),
        "duration": np.array([r.duration for r in R], dtype=np.float64),
        "n_steps": np.array([r.n_steps for r in R], dtype=np.int64),
        "t_start": np.array([r.t_start for r in R], dtype=np.float64),
        "rewards": np.array([r.rewards for r in R], dtype=np.float64).reshape(
            -1, len(DRIVE_NAMES)
        ),
        "end": np.array([END_REASONS.index(r.end) for r in R], dtype=np.int64),
        "chosen": np.array([CHOICE_KINDS.index(r.chosen) for r in R], dtype=np.int64),
    }
