"""The few lines a run ends with in the terminal: what was done, the key numbers, where.

:func:`terminal_summary` renders the run's story (:mod:`sporadic.report.story`) as a
``rich`` table -- for ``sporadic demo`` the story of the experiment, for other commands
their key numbers (:data:`KEY_METRICS` first) -- followed by the paths of the run
directory, the report and ``metrics.json``. It is plain text (no colour codes when the
output is not a terminal) and at most about 20 lines; ``--json`` prints the metrics instead.
:func:`sweep_summary` is a sweep's: its key numbers per condition with their 95 %
confidence intervals (:mod:`sporadic.report.sweep_data`), then where the report is.
"""

from __future__ import annotations

import io
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from sporadic.report.story import Line, is_demo, story

__all__ = ["KEY_METRICS", "sweep_summary", "terminal_summary"]

KEY_METRICS: dict[str, tuple[str, ...]] = {
    "explore": ("goal", "n_traces", "simulated_seconds", "improving_fraction",
                "error_start_mean", "error_lowest_mean"),
    "learn-skills": ("approach-ball.traces_kept", "approach-ball.degrees",
                     "approach-ball.check.success_rate", "approach-charger.traces_kept",
                     "approach-charger.check.success_rate"),
    "learn-strategy": ("skills_source", "life_sim_s", "regions", "eval_edge_rate",
                       "eval_median_seconds", "drive_trace_edges",
                       "drive_trace_battery_empty"),
    "observe": ("lift_steps", "lift_delivered", "lift_visible_fraction", "push_steps",
                "push_visible_fraction"),
    "recognize": ("lift_viterbi_agreement", "lift_viterbi_link_found", "lift_viterbi_link_iou",
                  "lift_online_agreement", "lift_online_link_found", "push_viterbi_false_link",
                  "push_online_false_link", "skillset_viterbi_false_link"),
    "guided": ("condition_name", "reached", "seconds_to_goal", "traces_to_goal",
               "seconds_censored", "final_success", "goal_dims", "link_on_lift"),
}
"""The numbers a stage's summary shows first (dotted keys of its ``metrics.json``)."""

_MAX_LINES = 12


def terminal_summary(
    name: str,
    metrics: Mapping[str, Any],
    run_dir: str | os.PathLike[str],
    *,
    width: int = 100,
    report: str | os.PathLike[str] | None = None,
    what: str | None = None,
    wall_s: float | None = None,
) -> str:
    """The summary a command prints when it has finished; plain text.

    A head line (what was done, in how long), a table of the run's story or key numbers,
    then where the report and ``metrics.json`` are.

    Parameters
    ----------
    name : str
        The command (``"demo"``, ``"explore"``...).
    metrics : mapping
        The run's metrics (as in ``metrics.json``).
    run_dir : path
        The run directory.
    width : int
        Characters per line of the table.
    report : path, optional
        The HTML report, when one was written.
    what : str, optional
        One sentence on what the command did (its help).
    wall_s : float, optional
        Wall-clock seconds the run took.

    Returns
    -------
    str
        At most about 20 lines.
    """
    from rich import box
    from rich.table import Table

    lines: list[Line] = story(metrics, KEY_METRICS.get(name, ()))[:_MAX_LINES]
    took = f" in {wall_s:.0f} s" if wall_s is not None else ""
    head = f"sporadic {name}: done{took}."
    if what:
        head += f" {what.strip().rstrip('.')}."
    table = Table(box=box.SIMPLE, show_header=False, pad_edge=False, padding=(0, 1))
    table.add_column(style="bold", no_wrap=True)
    table.add_column()
    for line in lines:
        table.add_row(line.label, line.text)
    text = _render([head, table] if lines else [head], width)
    run = Path(run_dir)
    if report is not None:
        text.append(f"report:  {report}")
    text.append(f"metrics: {run / 'metrics.json'}  (--json prints them)")
    if not is_demo(metrics) and len(lines) == _MAX_LINES:
        text.append("         (more numbers in metrics.json and the report)")
    return "\n".join(line.rstrip() for line in text) + "\n"


_SWEEP_ROWS = 10


def sweep_summary(
    sweep_dir: str | os.PathLike[str],
    *,
    n_run: int,
    n_skipped: int,
    report: str | os.PathLike[str] | None = None,
    width: int = 100,
) -> str:
    """What ``sporadic sweep`` prints at the end; plain text, at most about 20 lines.

    Parameters
    ----------
    sweep_dir : path
        The sweep's directory.
    n_run, n_skipped : int
        Trials this call ran, and trials it found finished.
    report : path, optional
        The sweep's report, when one was written.
    width : int
        Characters per line of the table.
    """
    from rich import box
    from rich.table import Table

    from sporadic.report.sweep_data import fmt_estimate, sweep_numbers

    sw = sweep_numbers(sweep_dir)
    out = Path(sweep_dir)
    head = (f"sporadic sweep {sw.name}: {len(sw.records)} trials in {out} ({n_run} run, "
            f"{n_skipped} already finished).")
    table = Table(box=box.SIMPLE, pad_edge=False, padding=(0, 1))
    table.add_column("metric", style="bold", no_wrap=True)
    for cond, recs in sw.by_condition.items():
        table.add_column(f"{cond} (n={len(recs)})", justify="right")
    rows = sw.varying(_SWEEP_ROWS)
    for key in rows:
        cells = []
        for cond in sw.by_condition:
            est = sw.estimates[key].get(cond)
            if est is None:
                cells.append("—")
                continue
            ci = (f" [{fmt_estimate(est.low, est.method)}, {fmt_estimate(est.high, est.method)}]"
                  if est.low is not None and est.low != est.high else "")
            cells.append(fmt_estimate(est.mean, est.method) + ci)
        table.add_row(key, *cells)
    text = _render([head, table] if rows else [head], width)
    if rows:
        text.append("95 % intervals: Student t of the mean over seeds; Wilson for yes/no "
                    "outcomes.")
    if report is not None:
        text.append(f"report:  {report}")
    text.append(f"summary: {out / 'summary.csv'}  (every metric)")
    return "\n".join(line.rstrip() for line in text) + "\n"


def _render(items: list[Any], width: int) -> list[str]:
    from rich.console import Console

    buf = io.StringIO()
    console = Console(file=buf, width=width, force_terminal=False, color_system=None,
                      highlight=False, soft_wrap=False)
    for item in items:
        console.print(item, soft_wrap=isinstance(item, str))
    return buf.getvalue().rstrip("\n").split("\n")
