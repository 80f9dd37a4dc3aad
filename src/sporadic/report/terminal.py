"""The few lines a run ends with in the terminal: what was done, the key numbers, where.

:func:`terminal_summary` renders the run's story (:mod:`sporadic.report.story`) as a
``rich`` table -- for ``sporadic demo`` the story of the experiment, for other commands
their key numbers (:data:`KEY_METRICS` first) -- followed by the paths of the run
directory, the report and ``metrics.json``. It is plain text (no colour codes when the
output is not a terminal) and at most about 20 lines; ``--json`` prints the metrics instead.
"""

from __future__ import annotations

import io
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from sporadic.report.story import Line, is_demo, story

__all__ = ["KEY_METRICS", "terminal_summary"]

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
    report: str | os.PathLike[str] | None = None,
    what: str | None = None,
    wall_s: float | None = None,
    width: int = 100,
) -> str:
    """The summary a command prints when it has finished; plain text.

    Parameters
    ----------
    name : str
        The command (``"demo"``, ``"explore"``...).
    metrics : mapping
        The run's metrics (as in ``metrics.json``).
    run_dir : path
        The run directory.
    report : path, optional
        The HTML report, when one was written.
    what : str, optional
        One sentence on what the command did (its help).
    wall_s : float, optional
        Wall-clock seconds the run took.
    width : int
        Characters per line of the table.

    Returns
    -------
    str
        At most about 20 lines.
    """
    from rich import box
    from rich.console import Console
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
    buf = io.StringIO()
    console = Console(file=buf, width=width, force_terminal=False, color_system=None,
                      highlight=False, soft_wrap=False)
    console.print(head, soft_wrap=True)
    if lines:
        console.print(table)
    text = buf.getvalue().rstrip("\n").split("\n")
    run = Path(run_dir)
    if report is not None:
        text.append(f"report:  {report}")
    text.append(f"metrics: {run / 'metrics.json'}  (--json prints them)")
    if not is_demo(metrics) and len(lines) == _MAX_LINES:
        text.append("         (more numbers in metrics.json and the report)")
    return "\n".join(line.rstrip() for line in text) + "\n"
