"""A trained imitator as the paper's experiment keeps it: its knowledge, skill and cache.

:class:`TrainedImitator` is what :func:`sporadic.experiments.paper.train_imitator` returns
and caches (a directory per training budget); :func:`imitator_errors` are its skills' error
functions for an arena.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sporadic.experiments.rundir import atomic_write_json
from sporadic.imitation.build import ImitatorKnowledge, SkillVotes
from sporadic.skills.errors import approach_ball_error, approach_goal_error, arena_errors
from sporadic.skills.learned import LearnedSkill
from sporadic.strategy import load_strategy, save_strategy
from sporadic.world import Arena

__all__ = ["IMITATOR_ERRORS", "TrainedImitator", "imitator_errors"]


def _to_list(a: Any) -> list | None:
    """An optional array as JSON (None stays None)."""
    return None if a is None else np.asarray(a).tolist()


def _to_array(v: Any) -> np.ndarray | None:
    """What :func:`_to_list` wrote, back as floats (None stays None)."""
    return None if v is None else np.asarray(v, dtype=np.float64)


IMITATOR_ERRORS = (approach_ball_error, approach_goal_error)
"""The imitator's error functions, in skill order (approach ball, approach goal)."""


def imitator_errors(arena: Arena | None = None) -> tuple:
    """:data:`IMITATOR_ERRORS` for the platform of ``arena`` (see :func:`arena_errors`)."""
    e = arena_errors(arena)
    return (e["approach_ball"], e["approach_goal"])


@dataclass
class TrainedImitator:
    """A trained imitator: its skills and what recognition uses of it.

    Attributes
    ----------
    knowledge : ImitatorKnowledge
        Regions, SMDP, skills' error functions and votes.
    approach_ball : LearnedSkill
        The learned skill.
    stats : dict
        How it was trained (times, runs, regions, ...).
    path : Path or None
        Where it is saved.
    arena : Arena
        The arena it was trained in; its error functions are that arena's.
    """

    knowledge: ImitatorKnowledge
    approach_ball: LearnedSkill
    stats: dict
    path: Path | None = None
    arena: Arena = field(default_factory=Arena)

    def save(self, path: str | Path) -> Path:
        """Save into directory ``path`` (skill npz, strategy, votes npz, ``imitator.json``)."""
        d = Path(path)
        d.mkdir(parents=True, exist_ok=True)
        self.approach_ball.save(d / "approach_ball.npz")
        save_strategy(self.knowledge.layer, d / "strategy")
        for name, sv in zip(self.knowledge.skill_names, self.knowledge.votes, strict=True):
            sv.save(d / f"votes_{name}.npz")
        atomic_write_json(d / "imitator.json", {
            "fields": list(self.knowledge.fields),
            "skill_names": list(self.knowledge.skill_names),
            "control_dt": self.knowledge.control_dt,
            "change_range": _to_list(self.knowledge.change_range),
            "change_by_span": _to_list(self.knowledge.change_by_span),
            "novelty_fields": list(self.knowledge.novelty_fields),
            "field_by_span": _to_list(self.knowledge.field_by_span),
            "stats": self.stats,
            "arena": dataclasses.asdict(self.arena),
        })
        self.path = d
        return d

    @classmethod
    def load(cls, path: str | Path) -> TrainedImitator:
        """Read what :meth:`save` wrote."""
        d = Path(path)
        meta = json.loads((d / "imitator.json").read_text())
        layer = load_strategy(d / "strategy")
        names = tuple(meta["skill_names"])
        votes = tuple(SkillVotes.load(d / f"votes_{n}.npz") for n in names)
        skill = LearnedSkill.load(d / "approach_ball.npz", error=approach_ball_error)
        arena = Arena(**meta.get("arena", {}))
        knowledge = ImitatorKnowledge(
            layer=layer, fields=tuple(meta["fields"]), skill_names=names,
            error_fns=imitator_errors(arena), votes=votes, control_dt=float(meta["control_dt"]),
            change_range=_to_array(meta.get("change_range")),
            change_by_span=_to_array(meta.get("change_by_span")),
            novelty_fields=tuple(meta.get("novelty_fields", ())),
            field_by_span=_to_array(meta.get("field_by_span")),
        )
        return cls(knowledge, skill, dict(meta["stats"]), d, arena)
