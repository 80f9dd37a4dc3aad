"""What a sweep's directory holds, as the sweep's report and terminal summary read it.

A sweep directory (``sporadic sweep NAME``, see
:func:`sporadic.experiments.registry.sweep_experiment`) holds ``sweep.json`` (experiment,
seeds, conditions, trial ids), a record per finished trial in ``trials/<id>.json`` (its
metrics) and each trial's run directory in ``runs/<id>/``. :func:`sweep_numbers` reads it
into :class:`SweepNumbers`: the trials in sweep order, the records of those finished, and
per metric and condition an :class:`~sporadic.report.intervals.Estimate` (mean and 95 %
confidence interval over the condition's finished trials).

Metrics are the numbers and yes/no values of a trial's ``metrics.json`` (nested ones by
their dotted key). A *curve* is a metric that is a list of points: dicts sharing numeric
fields (the x is the first, the value the last: a learning curve's ``seconds`` and
``success``) or ``[x, value]`` pairs; its x must not decrease (:func:`find_curves`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sporadic.experiments.rundir import RunDir
from sporadic.report.html import _flatten
from sporadic.report.intervals import Estimate, estimate
from sporadic.report.story import fmt_number

__all__ = ["SWEEP_JSON", "Curve", "SweepNumbers", "find_curves", "fmt_estimate", "is_sweep",
           "sweep_numbers", "value_at"]

SWEEP_JSON = "sweep.json"
"""The file that makes a run directory a sweep's."""

CONFIDENCE = 0.95
"""Coverage of every interval of the sweep's report."""


def is_sweep(run_dir: str | Path) -> bool:
    """Whether ``run_dir`` is a sweep's directory (it has ``sweep.json`` and ``trials/``)."""
    run = Path(run_dir)
    return (run / SWEEP_JSON).is_file() and (run / "trials").is_dir()


@dataclass(frozen=True)
class Curve:
    """A curve metric of one trial: points with an x field and a value field.

    Attributes
    ----------
    key : str
        Dotted key of the metric (``"curve"``, ``"guided.curve"``, ``"f_t"``).
    x, y : str
        Names of the x field and of the value field of the points.
    points : list of dict
        ``{x: ..., y: ...}`` per point, x not decreasing.
    """

    key: str
    x: str
    y: str
    points: list[dict[str, float]]


def _num(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _as_curve(key: str, value: Any) -> Curve | None:
    if not isinstance(value, list) or len(value) < 2:
        return None
    if all(isinstance(p, Mapping) for p in value):
        fields = [k for k, v in value[0].items() if _num(v)]
        fields = [k for k in fields if all(_num(p.get(k)) for p in value)]
        if len(fields) < 2:
            return None
        x, y = fields[0], fields[-1]
    elif all(isinstance(p, list | tuple) and len(p) >= 2 and _num(p[0]) and _num(p[1])
             for p in value):
        x, y = "x", "y"
        value = [{"x": p[0], "y": p[1]} for p in value]
    else:
        return None
    points = [{x: float(p[x]), y: float(p[y])} for p in value]
    xs = [p[x] for p in points]
    if any(b < a for a, b in zip(xs, xs[1:], strict=False)):
        return None
    return Curve(key, x, y, points)


def find_curves(metrics: Mapping[str, Any]) -> list[Curve]:
    """The curve metrics of one trial (see the module docstring), in key order.

    Examples
    --------
    >>> m = {"curve": [{"seconds": 0, "traces": 0, "success": 0.0},
    ...                {"seconds": 30, "traces": 9, "success": 0.5}],
    ...      "f_t": [[0, 0.0], [10, 0.2]], "goal_dims": ["d_z", "h_b"], "n": 3}
    >>> [(c.key, c.x, c.y) for c in find_curves(m)]
    [('curve', 'seconds', 'success'), ('f_t', 'x', 'y')]
    """
    out = []

    def walk(node: Mapping[str, Any], prefix: str) -> None:
        for k, v in node.items():
            if isinstance(v, Mapping):
                walk(v, f"{prefix}{k}.")
            elif (curve := _as_curve(f"{prefix}{k}", v)) is not None:
                out.append(curve)

    walk(metrics, "")
    return out


def _ordered_metrics(records: Sequence[Mapping[str, Any]], first: Sequence[str]) -> list[str]:
    keys: list[str] = []
    for rec in records:
        for k, v in _flatten(rec["metrics"]):
            if k not in keys and (v is None or isinstance(v, bool | int | float)):
                keys.append(k)
    lead = [k for k in first if k in keys]
    return lead + [k for k in keys if k not in lead]


def value_at(metrics: Mapping[str, Any], key: str) -> Any:
    """The value at dotted ``key`` of nested ``metrics``; None where there is none."""
    node: Any = metrics
    for part in key.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return None
        node = node[part]
    return node


def _estimates(by_cond: Mapping[str, list[Mapping[str, Any]]], keys: Sequence[str]
               ) -> dict[str, dict[str, Estimate | None]]:
    return {k: {c: estimate([value_at(r["metrics"], k) for r in recs], CONFIDENCE)
                for c, recs in by_cond.items()} for k in keys}


def _varies(by_cond: Mapping[str, list[Mapping[str, Any]]], key: str) -> bool:
    """Whether the metric differs between trials (a constant says nothing about the arms)."""
    return len({json.dumps(value_at(r["metrics"], key))
                for recs in by_cond.values() for r in recs}) > 1


def fmt_estimate(value: float | None, method: str) -> str:
    """A mean or bound as shown: a percent for a proportion (Wilson), else a number."""
    if value is None:
        return "—"
    if method == "wilson":
        return fmt_number(value, "percent")
    return fmt_number(int(value) if float(value).is_integer() else float(value))


def _load(opened: RunDir, problems: list[str]
          ) -> tuple[dict[str, Any], list[dict[str, Any]], dict[str, dict[str, Any]]]:
    """(sweep.json, the trials in sweep order, trial id -> record)."""
    try:
        spec = opened.read_json(SWEEP_JSON)
    except (OSError, ValueError) as err:
        problems.append(str(err))
        spec = {}
    spec = spec if isinstance(spec, dict) else {}
    records: dict[str, dict[str, Any]] = {}
    for path in opened.files("trials"):
        if path.suffix != ".json":
            continue
        try:
            rec = json.loads(opened.read_text(path))
            records[rec["trial"]["id"]] = rec
        except (OSError, ValueError, KeyError, TypeError) as err:
            problems.append(f"trials/{path.name} is unreadable ({err})")
    ids = [i for i in spec.get("trial_ids", []) if isinstance(i, str)]
    ids += sorted(i for i in records if i not in ids)
    trials = []
    for i in ids:
        if i in records:
            t = records[i]["trial"]
            trials.append({"id": i, "condition": str(t["condition"]), "seed": t["seed"]})
        else:  # not finished: its condition and seed are in its id
            cond, _, rest = i.rpartition("-s")
            seed = rest.split("-", 1)[0]
            trials.append({"id": i, "condition": cond,
                           "seed": int(seed) if seed.isdigit() else seed})
    return spec, trials, records


def _experiment(name: str) -> Any:
    from sporadic.experiments import registry

    try:
        return registry.get(name)
    except ValueError:
        return None


@dataclass
class SweepNumbers:
    """A sweep as its report shows it.

    Attributes
    ----------
    name : str
        The experiment swept.
    experiment : Experiment or None
        Its registry entry (help, conditions' overrides), if it is registered here.
    spec : dict
        ``sweep.json``.
    trials : list of dict
        ``{"id", "condition", "seed"}`` of every trial, in sweep order.
    records : dict
        Trial id -> record, of the finished trials.
    by_condition : dict
        Condition -> the records of its finished trials.
    keys : list of str
        Metric keys (the experiment's key metrics first).
    estimates : dict
        Metric key -> condition -> :class:`Estimate` (None: not a number there).
    headline : list of str
        The few metrics worth a line of the summary: key metrics, then metrics that vary.
    problems : list of str
        Files that could not be read.
    """

    name: str
    experiment: Any
    spec: dict[str, Any]
    trials: list[dict[str, Any]]
    records: dict[str, dict[str, Any]]
    by_condition: dict[str, list[dict[str, Any]]]
    keys: list[str]
    estimates: dict[str, dict[str, Estimate | None]]
    headline: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    def varying(self, n: int, skip: Sequence[str] = ()) -> list[str]:
        """Up to ``n`` metrics to show: key metrics, then those that vary over trials."""
        from sporadic.report.terminal import KEY_METRICS

        shown = [k for k in self.keys if k not in skip
                 and any(e is not None for e in self.estimates[k].values())]
        lead = [k for k in KEY_METRICS.get(self.name, ()) if k in shown]
        rest = [k for k in shown if k not in lead and _varies(self.by_condition, k)]
        return (lead + rest)[:n]


def sweep_numbers(run_dir: str | Path) -> SweepNumbers:
    """Read sweep directory ``run_dir`` (finished or not) into :class:`SweepNumbers`."""
    from sporadic.report.terminal import KEY_METRICS

    opened = RunDir.open(Path(run_dir))
    problems: list[str] = []
    spec, trials, records = _load(opened, problems)
    name = str(spec.get("experiment", opened.path.name))
    by_cond: dict[str, list[dict[str, Any]]] = {}
    for t in trials:
        by_cond.setdefault(t["condition"], [])
        if t["id"] in records:
            by_cond[t["condition"]].append(records[t["id"]])
    done = [records[t["id"]] for t in trials if t["id"] in records]
    keys = _ordered_metrics(done, KEY_METRICS.get(name, ()))
    numbers = SweepNumbers(name, _experiment(name), spec, trials, records, by_cond, keys,
                           _estimates(by_cond, keys), problems=problems)
    numbers.headline = numbers.varying(3)
    return numbers
