"""The detailed numbers of a run as tables with rows and columns, each metric explained.

``metrics.json`` nests its numbers (``lift.viterbi.link_iou``); a reader wants a table of
methods against variants for each metric, with one line saying what the metric is.
:func:`metric_tables` turns a run's metrics into :class:`Table` s:

- a *recognition* block (variant -> method -> metric, as ``sporadic demo`` and the paper's
  experiment write it): one table per metric, methods as rows, variants as columns;
- every other group of scalars (``guided``, ``imitator``, the top level...): one table of
  name, value and what it means;
- lists of records (rows of dicts): a table of their own.

:data:`METRIC_HELP` holds the one-line explanations; a name without one is shown without.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = ["METHOD_HELP", "METRIC_HELP", "Table", "metric_tables"]

METRIC_HELP: dict[str, str] = {
    # recognition of one episode (experiments.paper.episode_metrics)
    "agreement": "Mean over the true classes (B, G, lift) of the fraction of their steps "
                 "recognised as that class.",
    "recall_B": "Fraction of the demonstrator's approach-ball steps recognised as the "
                "imitator's approach ball (B).",
    "recall_G": "Fraction of the approach-goal (or push) steps recognised as the imitator's "
                "approach goal (G).",
    "recall_link": "Fraction of the lift's steps inside a missing link.",
    "link_found": "Whether a missing link overlaps the true lift.",
    "link_iou": "Intersection over union of the best missing link with the true lift "
                "(1: exactly the lift).",
    "n_links": "Missing links reported in the episode.",
    "extra_links": "Missing links that do not touch the lift (false alarms).",
    "false_link": "Control episode (no skill the imitator lacks): whether a missing link was "
                  "reported anyway.",
    "n_steps": "Observed steps t -> t+1 scored (0.1 s each).",
    "lift_span": "Steps of the true lift [start, end).",
    # an observed episode
    "steps": "Control steps (0.1 s) of the observed episode.",
    "delivered": "Whether the demonstrator put the ball onto the platform.",
    "visible_fraction": "Fraction of the steps in which the imitator saw the demonstrator.",
    # guided exploration (experiments.guided.guided_trial)
    "reached": "Whether the task success reached the goal within the exploration budget.",
    "seconds_to_goal": "Simulated seconds of exploration (and practice) until the goal was "
                       "reached.",
    "traces_to_goal": "Exploration tries (traces) until the goal was reached.",
    "seconds_censored": "Exploration spent, capped at the budget when the goal was not "
                        "reached.",
    "traces_spent": "Exploration tries (traces) spent in all.",
    "success": "Task success of the last test in the learning loop.",
    "final_success": "Task success after learning, re-measured on fresh starts.",
    "final_measured": "Whether the final success was measured (a new skill had joined).",
    "n_final": "Test episodes of the final task success.",
    "n_fits": "Times a skill was fitted to the traces explored so far.",
    "n_improving": "Traces that reduced the exploration goal's error.",
    "n_events": "Skill runs of the tests and practice that ended with a delivery.",
    "goal_dims": "Perception fields the missing link changed: the exploration goal.",
    "goal_novel": "Whether the goal changes a field none of the imitator's skills moves.",
    "link_on_lift": "Fraction of the true lift inside the explored missing link.",
    "own_moved": "Perception fields the imitator's own skills move (watched in its life).",
    "condition_name": "Condition of the trial (guided, unguided...).",
    "wall_s": "Wall-clock seconds of this part of the run.",
    "video": "Video of one delivery after learning.",
    # the imitator's training (experiments.paper.train_imitator)
    "training_key": "Hash of the training config; a trained imitator is reused under it.",
    "imitator_seed": "Seed of the imitator's training.",
    "explore_wall_s": "Wall-clock seconds of exploring approach ball.",
    "life_wall_s": "Wall-clock seconds of the imitator's life (learning its strategy).",
    "life_sim_s": "Simulated seconds the imitator lived to learn its strategy.",
    "episodes": "Episodes of the imitator's life (the world reset between them).",
    "runs": "Skill runs in the imitator's life.",
    "runs_per_skill": "Skill runs in its life, per skill (approach ball, approach goal).",
    "regions": "Regions of the imitator's state abstraction at the end of its life.",
    "calibration_steps": "Steps from which each skill's votes were calibrated.",
    "approach_ball_degrees": "Polynomial degree of each actuator of the learned approach ball "
                             "(Fig. 2).",
    "change_range": "Range of each skill's error change per step seen in its own runs.",
    # the scripted demonstration of the demo's first stage
    "demonstration_delivered": "Whether the scripted demonstration delivered the ball.",
    "demonstration_sim_time_s": "Simulated seconds of the scripted demonstration.",
    "demonstration_tipped": "Whether the robot tipped over in it.",
}
"""One line per metric name (the last part of its dotted key)."""

METHOD_HELP: dict[str, str] = {
    "viterbi": "exact decoder of RECOGNIZE's model",
    "online": "Alg. 1 as printed (forward recursion)",
    "argmax": "baseline: best vote per step",
    "greedy": "baseline: nearest region, its greedy skill",
}
"""What each recognition method is (row labels of the recognition tables)."""

_GROUP_TITLES = {
    "": "Run",
    "guided": "Guided exploration of the missing link",
    "imitator": "The imitator's training",
}


@dataclass
class Table:
    """A table of the report.

    Attributes
    ----------
    title : str
        Heading.
    help : str
        One line saying what the numbers are.
    columns : list of str
        Column headings (the first is the row label's).
    rows : list of list
        Cells, row by row.
    key : str
        Where the numbers come from in ``metrics.json`` (dotted prefix).
    notes : list of str
        Per-row explanations shown below the table (name: explanation), if any.
    """

    title: str
    help: str
    columns: list[str]
    rows: list[list[Any]]
    key: str = ""
    notes: list[str] = field(default_factory=list)


def _is_scalar(value: Any) -> bool:
    return value is None or isinstance(value, bool | int | float | str)


def _is_short_list(value: Any) -> bool:
    return isinstance(value, list) and len(value) <= 12 and all(
        _is_scalar(v) or (isinstance(v, list) and len(v) <= 4 and all(map(_is_scalar, v)))
        for v in value
    )


def _is_records(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, Mapping) for v in value)


def _recognition_block(metrics: Mapping[str, Any]) -> dict[str, dict[str, Mapping[str, Any]]]:
    """Map variant -> method -> metrics, for the groups that hold per-method dicts."""
    block: dict[str, dict[str, Mapping[str, Any]]] = {}
    for variant, value in metrics.items():
        if not isinstance(value, Mapping):
            continue
        methods = {m: v for m, v in value.items() if m in METHOD_HELP and isinstance(v, Mapping)}
        if methods:
            block[variant] = methods
    return block


def _recognition_tables(block: Mapping[str, Mapping[str, Mapping[str, Any]]]) -> list[Table]:
    variants = list(block)
    methods = [m for m in METHOD_HELP if any(m in block[v] for v in variants)]
    names: list[str] = []
    for v in variants:
        for m in block[v].values():
            for k, val in m.items():
                if k not in names and _is_scalar(val) and k != "n_steps":
                    names.append(k)
    tables = []
    for name in names:
        present = [v for v in variants if any(name in block[v].get(m, {}) for m in methods)]
        rows = [
            [f"{m} ({METHOD_HELP[m]})", *(block[v].get(m, {}).get(name) for v in present)]
            for m in methods
        ]
        tables.append(Table(
            title=name, help=METRIC_HELP.get(name, ""), columns=["method", *present], rows=rows,
            key=f"<variant>.<method>.{name}",
        ))
    return tables


def _episode_table(block: Mapping[str, Any], metrics: Mapping[str, Any]) -> Table | None:
    names: list[str] = []
    for v in block:
        for k, val in metrics[v].items():
            if k not in METHOD_HELP and _is_scalar(val) and k not in names:
                names.append(k)
    if not names:
        return None
    return Table(
        title="observed episodes",
        help="The demonstrations the imitator watched, one column per variant.",
        columns=["", *block], rows=[[n, *(metrics[v].get(n) for v in block)] for n in names],
        notes=[f"{n}: {METRIC_HELP[n]}" for n in names if n in METRIC_HELP],
    )


def _kv_table(title: str, items: Sequence[tuple[str, Any]], key: str) -> Table:
    return Table(
        title=title, help="", columns=["", "value", "what it is"],
        rows=[[k, v, METRIC_HELP.get(k.rsplit(".", 1)[-1], "")] for k, v in items], key=key,
    )


def metric_tables(metrics: Mapping[str, Any]) -> list[Table]:
    """The tables of a run's metrics (see the module docstring).

    Examples
    --------
    >>> m = {"lift": {"steps": 9, "viterbi": {"agreement": 0.9}, "online": {"agreement": 0.8}},
    ...      "push": {"steps": 7, "viterbi": {"agreement": 0.7}}, "wall_s": 3.0}
    >>> [(t.title, t.columns) for t in metric_tables(m)]  # doctest: +NORMALIZE_WHITESPACE
    [('agreement', ['method', 'lift', 'push']), ('observed episodes', ['', 'lift', 'push']),
     ('Run', ['', 'value', 'what it is'])]
    >>> metric_tables(m)[0].rows[1]
    ['online (Alg. 1 as printed (forward recursion))', 0.8, None]
    """
    tables: list[Table] = []
    block = _recognition_block(metrics)
    if block:
        tables.extend(_recognition_tables(block))
        episodes = _episode_table(block, metrics)
        if episodes is not None:
            tables.append(episodes)
    groups: dict[str, list[tuple[str, Any]]] = {"": []}
    records: list[tuple[str, list[Mapping[str, Any]]]] = []

    def walk(node: Mapping[str, Any], prefix: str, group: str) -> None:
        for k, v in node.items():
            name = f"{prefix}{k}"
            if isinstance(v, Mapping) and v:
                if group:
                    walk(v, f"{name}.", group)
                else:  # a group of the top level gets a table of its own
                    walk(v, "", k)
            elif _is_records(v):
                records.append((f"{group}.{name}" if group else name, list(v)))
            elif _is_scalar(v) or _is_short_list(v):
                groups.setdefault(group, []).append((name, v))

    walk({k: v for k, v in metrics.items() if k not in block}, "", "")
    for group, items in groups.items():
        if items:
            tables.append(_kv_table(_GROUP_TITLES.get(group, group), items, group))
    for name, rows in records:
        columns: list[str] = []
        for row in rows:
            columns.extend(c for c in row if c not in columns)
        tables.append(Table(title=name, help=METRIC_HELP.get(name.rsplit(".", 1)[-1], ""),
                            columns=columns, rows=[[r.get(c) for c in columns] for r in rows],
                            key=name))
    return tables
