"""report layer: figures, videos and the HTML report of a run directory.

Public names are loaded lazily from their modules on first use, so importing the package
is cheap and a broken sibling module does not break the others.

- :mod:`~sporadic.report.html`: ``build_report``;
- :mod:`~sporadic.report.markdown`: ``render_markdown``;
- :mod:`~sporadic.report.story`: ``demo_story``, ``metric_story`` (the summary in words);
- :mod:`~sporadic.report.tables`: ``metric_tables`` (the detailed numbers);
- :mod:`~sporadic.report.terminal`: ``terminal_summary`` (what a command prints at the end).
"""

import importlib
from typing import Any

_EXPORTS = {
    "sporadic.report.html": ("build_report",),
    "sporadic.report.markdown": ("render_markdown",),
    "sporadic.report.story": ("demo_story", "metric_story"),
    "sporadic.report.tables": ("metric_tables",),
    "sporadic.report.terminal": ("terminal_summary",),
}
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'sporadic.report' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
