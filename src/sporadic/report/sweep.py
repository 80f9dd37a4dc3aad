"""The report of a sweep: one page for the whole of seeds x conditions.

:func:`build_sweep_report` reads a sweep's directory (:mod:`sporadic.report.sweep_data`)
and writes ``report.html`` there, read from the top down:

1. a *summary*: what was swept, how many trials finished, the headline numbers per
   condition with their 95 % confidence intervals;
2. the *curves*: every metric that is a curve (a list of points such as a learning curve's
   ``{"seconds", "success"}``, or ``[t, f]`` pairs), the mean of each condition over its
   seeds with a 95 % band (:func:`sporadic.report.fig_learning.mean_band`);
3. the *per-condition table*: each numeric metric as mean [low, high] per condition, the
   interval's method named (:mod:`sporadic.report.intervals`: Student t for numbers, Wilson
   for yes/no outcomes), with the metric's one-line explanation;
4. the *trials*: one row each, linking the trial's own ``report.html``;
5. the files (``results.csv``, ``summary.csv``), the base config and the provenance.

A curve is read as a step function of its x (the value holds until the next point and
after the trial's last point). The figures are drawn into the page itself (PNG data), so
that the report adds no file to the sweep directory but ``report.html`` and the trials'
own reports (``runs/<id>/report.html``, written here too).
"""

from __future__ import annotations

import base64
import html
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any
from urllib.parse import quote

import numpy as np

from sporadic.experiments.rundir import RunDir
from sporadic.report.html import (
    _flatten,
    _fmt,
    _kv_table,
    _number_html,
    _provenance_html,
    _write_page,
)
from sporadic.report.intervals import METHODS, Estimate
from sporadic.report.story import Number, fmt_number
from sporadic.report.sweep_data import (
    Curve,
    SweepNumbers,
    find_curves,
    fmt_estimate,
    sweep_numbers,
    value_at,
)
from sporadic.report.tables import METRIC_HELP

__all__ = ["build_sweep_report"]

MAX_CURVES = 6
"""Curve metrics drawn at most (the first ones found)."""
MAX_TRIAL_METRICS = 4
"""Metrics shown per trial in the trials table (the experiment's key metrics first)."""
N_HEADLINE = 3
"""Metrics in the summary block."""

_SWEEP_CSS = """
#summary li { grid-template-columns: minmax(7.5rem, max-content) 1fr; column-gap: .8rem; }
.ci { color: #4a5568; font-size: .85em; white-space: nowrap; }
.miss { color: #9b2c2c; font-size: .8em; }
td.cell { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
.failed { color: #9b2c2c; font-weight: 600; }
"""

_AXIS_LABELS = {
    "seconds": "exploration spent (simulated s)",
    "traces": "exploration tries (traces)",
    "success": "task success",
    "time": "simulated time (s)",
    "f": "fraction of learners that deliver",
}


# ----------------------------------------------------------------------------- curves


def _curve_figure(key: str, by_condition: Mapping[str, list[Curve]]) -> str:
    from sporadic.report._plot import png_bytes, pyplot
    from sporadic.report.fig_learning import band_axes, curve_on_grid

    curves = [c for cs in by_condition.values() for c in cs]
    x, y = curves[0].x, curves[0].y
    lo = min(c.points[0][x] for c in curves)
    hi = max(c.points[-1][x] for c in curves)
    grid = np.linspace(lo, hi if hi > lo else lo + 1.0, 400)
    values = {cond: np.stack([curve_on_grid(c.points, grid, key=x, value=y) for c in cs])
              for cond, cs in by_condition.items() if cs}
    ys = np.concatenate([v.ravel() for v in values.values()])
    unit = bool(np.all((ys >= 0) & (ys <= 1)))
    fig, ax = pyplot().subplots(figsize=(7.5, 4.0))
    band_axes(ax, grid, values, clip=(0.0, 1.0) if unit else None)
    ax.set_xlabel(_AXIS_LABELS.get(x, x))
    ax.set_ylabel(_AXIS_LABELS.get(y, y))
    if unit:
        ax.set_ylim(-0.02, 1.02)
    ax.set_title(f"{key}: mean over seeds, 95 % band", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=9, loc="best")
    fig.tight_layout()
    data = base64.b64encode(png_bytes(fig, dpi=110)).decode("ascii")
    n = {cond: len(cs) for cond, cs in by_condition.items()}
    cap = (f"{html.escape(key)} ({html.escape(_AXIS_LABELS.get(y, y))} against "
           f"{html.escape(_AXIS_LABELS.get(x, x))}): the mean of each condition over its "
           f"seeds ({', '.join(f'{html.escape(c)} n={k}' for c, k in n.items())}) and the "
           "95 % Student t confidence band of that mean at every point. Each trial's curve "
           "is a step function: a value holds until the trial's next point, and after its "
           "last point to the end of the axis.")
    return (f'<figure class=curve data-key="{html.escape(key)}">'
            f'<img src="data:image/png;base64,{data}" alt="{html.escape(key)} by condition">'
            f"<figcaption>{cap}</figcaption></figure>")


# ----------------------------------------------------------------------------- numbers


def _cell(key: str, cond: str, est: Estimate | None, n_trials: int) -> str:
    if est is None:
        return "<td class=cell>—</td>"
    text = fmt_estimate(est.mean, est.method)
    ci = f" <span class=ci>{html.escape(_ci_text(est))}</span>" if _ci_text(est) else ""
    miss = (f" <span class=miss>{est.n} of {n_trials}</span>"
            if est.n != n_trials else "")
    data = " ".join(f'data-{a}="{html.escape(json.dumps(getattr(est, a)))}"'
                    for a in ("n", "mean", "low", "high")) + f' data-method="{est.method}"'
    return (f'<td class=cell data-key="{html.escape(key)}" data-condition="{html.escape(cond)}" '
            f"{data}>{html.escape(text)}{ci}{miss}</td>")


def _condition_table(ests: Mapping[str, Mapping[str, Estimate | None]],
                     n_by_cond: Mapping[str, int]) -> str:
    conds = list(n_by_cond)
    head = ("<tr><th>metric</th>"
            + "".join(f"<th>{html.escape(c)} (n={n_by_cond[c]})</th>" for c in conds)
            + "<th>interval</th><th>what it is</th></tr>")
    rows = []
    for key, per in ests.items():
        methods = {e.method for e in per.values() if e is not None}
        if not methods:
            continue
        method = "Wilson" if methods == {"wilson"} else "t"
        help_ = METRIC_HELP.get(key.rsplit(".", 1)[-1], "")
        rows.append(f"<tr><th>{html.escape(key)}</th>"
                    + "".join(_cell(key, c, per[c], n_by_cond[c]) for c in conds)
                    + f"<td>{method}</td><td>{html.escape(help_)}</td></tr>")
    return f"<table id=per-condition>{head}{''.join(rows)}</table>"


# ----------------------------------------------------------------------------- trials


def _trial_link(run: Path, trial_id: str) -> str:
    for rel in (f"runs/{trial_id}/report.html", f"runs/{trial_id}/metrics.json"):
        if (run / rel).is_file():
            return f'<a href="{quote(rel)}">{html.escape(trial_id)}</a>'
    return html.escape(trial_id)


def _trial_reports(run: Path, sw: SweepNumbers) -> None:
    """Write each finished trial's own report.html (cheap: its figures exist already)."""
    from sporadic.report.html import build_report
    from sporadic.report.terminal import KEY_METRICS

    for t in sw.trials:
        path = run / "runs" / t["id"]
        if t["id"] in sw.records and (path / RunDir.META).is_file():
            build_report(path, title=f"{sw.name}: {t['condition']}, seed {t['seed']}",
                         what=getattr(sw.experiment, "help", None),
                         key_metrics=KEY_METRICS.get(sw.name, ()))


def _trials_table(run: Path, trials: Sequence[Mapping[str, Any]],
                  records: Mapping[str, Mapping[str, Any]], keys: Sequence[str]) -> str:
    head = ("<tr><th>trial</th><th>condition</th><th>seed</th><th>status</th>"
            + "".join(f"<th>{html.escape(k)}</th>" for k in keys)
            + "<th>wall (s)</th></tr>")
    rows = []
    for t in trials:
        rec = records.get(t["id"])
        if rec is not None:
            status = "done"
            cells = "".join(f"<td class=cell>{html.escape(_fmt(value_at(rec['metrics'], k)))}</td>"
                            for k in keys)
            wall = _fmt(rec.get("elapsed_s"))
        else:
            err = f"trials/{t['id']}.error.txt"
            status = (f'<a class=failed href="{quote(err)}">failed</a>'
                      if (run / err).is_file() else "not run yet")
            cells = "<td></td>" * len(keys)
            wall = ""
        rows.append(f"<tr><td>{_trial_link(run, t['id'])}</td><td>{html.escape(t['condition'])}"
                    f"</td><td class=cell>{t['seed']}</td><td>{status}</td>{cells}"
                    f"<td class=cell>{html.escape(wall)}</td></tr>")
    return f"<table id=trials-table>{head}{''.join(rows)}</table>"


# ----------------------------------------------------------------------------- page


def _summary(sw: SweepNumbers, status: str) -> str:
    conds = list(sw.by_condition)
    seeds = sorted({t["seed"] for t in sw.trials}, key=str)
    done = len(sw.records)
    wall = math.fsum(float(r.get("elapsed_s") or 0.0) for r in sw.records.values())
    exp = sw.experiment
    what = f"Experiment {sw.name}" + (f": {exp.help}" if exp is not None and exp.help else ".")
    cards = [(f"{done} of {len(sw.trials)}", "trials finished"),
             (str(len(conds)), "conditions"), (str(len(seeds)), "seeds per condition"),
             (fmt_number(wall, "seconds"), "of compute (sum over trials)")]
    parts = ['<section id="summary"><h2>Summary</h2>', status,
             f"<p class=what>{html.escape(what)}</p><div class=cards>"]
    parts += [f"<div class=card><b>{html.escape(v)}</b><span class=cap>{html.escape(c)}</span>"
              "</div>" for v, c in cards]
    parts.append("</div><ol>")
    overrides = getattr(exp, "conditions", {}) or {}
    cond_text = "; ".join(
        c + (f" ({', '.join(f'{k}={v!r}' for k, v in overrides[c].items())})"
             if overrides.get(c) else "") for c in conds)
    parts.append(f"<li><span class=label>conditions</span><span>{html.escape(cond_text)}"
                 "</span></li>")
    for key in sw.headline:
        bits = []
        for cond in conds:
            est = sw.estimates[key].get(cond)
            if est is None:
                continue
            text = fmt_estimate(est.mean, est.method)
            num = _number_html(Number(f"{cond}.{key}", est.mean, text))
            bits.append(f"{html.escape(cond)} {num}{html.escape(_ci_text(est))}")
        if bits:
            parts.append(f"<li><span class=label>{html.escape(key)}</span><span>"
                         + "; ".join(bits) + "</span></li>")
    parts.append("<li><span class=label>intervals</span><span>95 % confidence intervals: "
                 f"{html.escape(METHODS['t'])} for numbers, {html.escape(METHODS['wilson'])} "
                 "for yes/no outcomes.</span></li></ol></section>")
    return "".join(parts)


def _ci_text(est: Estimate) -> str:
    """`` [low, high]``, or nothing when there is no interval (one value, or no spread)."""
    if est.low is None or est.high == est.low:
        return ""
    return f" [{fmt_estimate(est.low, est.method)}, {fmt_estimate(est.high, est.method)}]"


def build_sweep_report(run_dir: str | Path, *, title: str | None = None,
                       filename: str = "report.html") -> Path:
    """Write the report of sweep directory ``run_dir`` (module docstring); returns its path.

    Parameters
    ----------
    run_dir : path
        A sweep's directory (:func:`sporadic.report.sweep_data.is_sweep`), finished or not.
    title : str, optional
        Page title; default ``"Sweep of <experiment>"``.
    filename : str
        Name of the report file inside ``run_dir``.
    """
    run = Path(run_dir)
    opened = RunDir.open(run)
    sw = sweep_numbers(run)
    problems = sw.problems
    title = title if title is not None else f"Sweep of {sw.name}"
    try:
        meta = opened.read_json(RunDir.META)
    except (OSError, ValueError) as err:
        problems.append(str(err))
        meta = {}
    if opened.is_complete:
        try:
            done = opened.read_json(RunDir.COMPLETE)
        except (OSError, ValueError):
            done = {}
        status = (f'<span class="status complete">Complete '
                  f"({html.escape(str(done.get('completed_at', '')))})</span>")
        top = ""
    else:
        status = ('<span class="status incomplete">Incomplete: the sweep has not finished '
                  "(no COMPLETE marker); the numbers are over the trials finished so far."
                  "</span>")
        top = f"<p>{status}</p>"
    body = [f"<h1>{html.escape(title)}</h1>", _summary(sw, top)]

    curve_sets: dict[str, dict[str, list[Curve]]] = {}
    for cond, recs in sw.by_condition.items():
        for rec in recs:
            for c in find_curves(rec["metrics"]):
                curve_sets.setdefault(c.key, {k: [] for k in sw.by_condition})[cond].append(c)
    figs = [_curve_figure(key, per) for key, per in list(curve_sets.items())[:MAX_CURVES]
            if len({(c.x, c.y) for cs in per.values() for c in cs}) == 1]
    if figs:
        body.append('<section id="curves"><h2>Curves</h2><div class=row>' + "".join(figs)
                    + "</div></section>")

    n_by_cond = {c: len(recs) for c, recs in sw.by_condition.items()}
    if any(any(e is not None for e in per.values()) for per in sw.estimates.values()):
        body.append('<section id="conditions"><h2>Per condition</h2><p class=help>Each metric '
                    "over the finished trials of each condition: the mean and its 95 % "
                    "confidence interval in brackets (t: Student t interval of the mean over "
                    "seeds; Wilson: Wilson score interval of the proportion of trials, for "
                    "yes/no outcomes). \"k of n\": only k trials reported the metric.</p>"
                    f"<div class=tables>{_condition_table(sw.estimates, n_by_cond)}</div>"
                    "</section>")
    _trial_reports(run, sw)
    trial_keys = sw.varying(MAX_TRIAL_METRICS, skip=[k for k in sw.keys if k.endswith("wall_s")])
    body.append('<section id="trials"><h2>Trials</h2><p class=help>One run directory per '
                "trial; its name links the trial's own report.</p>"
                f"{_trials_table(run, sw.trials, sw.records, trial_keys)}</section>")
    files = [p.name for p in opened.files() if p.suffix in (".csv", ".json")
             and p.name not in (RunDir.META, RunDir.COMPLETE)]
    if files:
        body.append('<section id="files"><h2>Files</h2><ul>' + "".join(
            f'<li><a href="{quote(f)}">{html.escape(f)}</a></li>' for f in files)
            + "</ul></section>")
    sweep_rows = [(k, sw.spec[k]) for k in ("experiment", "seeds", "conditions", "backend")
                  if k in sw.spec]
    try:
        config = opened.read_json(RunDir.CONFIG_JSON)
    except (OSError, ValueError):
        config = None  # a sweep without config.json: the sweep's table only
    cfg_html = (_kv_table(_flatten(config), ("field", "value"))
                if isinstance(config, Mapping) and config else "")
    body.append('<section id="config"><h2>Config</h2>'
                f"{_kv_table(sweep_rows, ('sweep', 'value'))}"
                + (f"<h3>base config (each condition's overrides above)</h3>{cfg_html}"
                   if cfg_html else "") + "</section>")
    return _write_page(opened, filename, title, body, problems,
                      _provenance_html(run, meta, status), css=_SWEEP_CSS)
