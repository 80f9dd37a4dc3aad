"""report layer: figures, videos and the HTML report of a run directory (or of a sweep).

The public names below come from light modules (no matplotlib, no MuJoCo at import), so
importing the package stays cheap; the figure and video modules load what they draw with
when they are called.

- :mod:`~sporadic.report.html`: ``build_report`` (a run's page; a sweep's through
  :mod:`~sporadic.report.sweep`);
- :mod:`~sporadic.report.markdown`: ``render_markdown``;
- :mod:`~sporadic.report.story`: ``demo_story``, ``metric_story`` (the summary in words);
- :mod:`~sporadic.report.tables`: ``metric_tables`` (the detailed numbers);
- :mod:`~sporadic.report.terminal`: ``terminal_summary``, ``sweep_summary`` (what a command
  prints at the end);
- :mod:`~sporadic.report.intervals`: ``estimate`` (a sweep's confidence intervals).
"""

from sporadic.report.html import build_report
from sporadic.report.intervals import estimate
from sporadic.report.markdown import render_markdown
from sporadic.report.story import demo_story, metric_story
from sporadic.report.tables import metric_tables
from sporadic.report.terminal import sweep_summary, terminal_summary

__all__ = [
    "build_report",
    "demo_story",
    "estimate",
    "metric_story",
    "metric_tables",
    "render_markdown",
    "sweep_summary",
    "terminal_summary",
]
