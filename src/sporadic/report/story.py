"""The story of a run in words and numbers: what the report and the terminal open with.

A story is a list of :class:`Line` s, each a short label ("watched", "explained", ...) and a
sentence made of text and :class:`Number` s. Every number names the key of
``metrics.json`` it comes from (a dotted path such as ``guided.seconds_to_goal``) and holds
the raw value beside the text it is shown as, so that the HTML report can mark it
(``data-key``, ``data-value``) and a test can hold the page to the metrics.

:func:`demo_story` tells the paper's experiment end to end (``sporadic demo``): the
imitator watched one delivery, explained approach ball and approach goal with its own
skills, found the lift as a missing link, learned it in so many simulated seconds and
tries, and now delivers the ball itself -- or, on a small budget, says where it stopped.
:func:`metric_story` gives any other run its key numbers, one line each.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = [
    "Line",
    "Number",
    "demo_story",
    "fmt_number",
    "is_demo",
    "lookup",
    "metric_story",
    "story",
]


@dataclass(frozen=True)
class Number:
    """One number of the story.

    Attributes
    ----------
    key : str
        Dotted path of the value in ``metrics.json``.
    value : Any
        The value there, unchanged.
    text : str
        How it is shown ("80 %", "2,277 s").
    """

    key: str
    value: Any
    text: str


@dataclass(frozen=True)
class Line:
    """One line of the story: a short label and a sentence of text and numbers."""

    label: str
    parts: tuple[str | Number, ...]

    @property
    def text(self) -> str:
        """The sentence as plain text."""
        return "".join(p if isinstance(p, str) else p.text for p in self.parts)

    @property
    def numbers(self) -> list[Number]:
        """The numbers in the sentence."""
        return [p for p in self.parts if isinstance(p, Number)]


_MISSING = object()


def lookup(metrics: Mapping[str, Any], key: str, default: Any = _MISSING) -> Any:
    """The value at dotted path ``key`` of nested ``metrics``.

    Examples
    --------
    >>> lookup({"lift": {"viterbi": {"agreement": 0.9}}}, "lift.viterbi.agreement")
    0.9
    >>> lookup({}, "guided.reached", None) is None
    True
    """
    node: Any = metrics
    for part in key.split("."):
        if not isinstance(node, Mapping) or part not in node:
            if default is _MISSING:
                raise KeyError(f"metrics have no {key!r} (missing at {part!r})")
            return default
        node = node[part]
    return node


def fmt_number(value: Any, kind: str = "auto") -> str:
    """Text of a number in the story.

    ``kind`` is ``percent`` (0.8 -> "80 %"), ``seconds`` ("2,277 s"), ``int``, ``ratio``
    (two decimals) or ``auto``.

    Examples
    --------
    >>> fmt_number(0.8, "percent"), fmt_number(2276.9, "seconds"), fmt_number(0.6521, "ratio")
    ('80 %', '2,277 s', '0.65')
    >>> fmt_number(12345, "int"), fmt_number(True), fmt_number(None)
    ('12,345', 'yes', '—')
    """
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if not isinstance(value, int | float):
        return str(value)
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if kind == "percent":
        return f"{100 * value:.0f} %"
    if kind == "seconds":
        return f"{value:,.1f} s" if abs(value) < 100 else f"{value:,.0f} s"
    if kind == "int":
        return f"{int(round(value)):,}"
    if kind == "ratio":
        return f"{value:.2f}"
    if isinstance(value, int):
        return f"{value:,}"
    return f"{value:.4g}"


def _n(metrics: Mapping[str, Any], key: str, kind: str = "auto") -> Number:
    value = lookup(metrics, key)
    return Number(key, value, fmt_number(value, kind))


def is_demo(metrics: Any) -> bool:
    """Whether ``metrics`` are those of ``sporadic demo`` (recognition and guided learning)."""
    return (
        isinstance(metrics, Mapping)
        and isinstance(metrics.get("lift"), Mapping)
        and isinstance(lookup(metrics, "lift.viterbi", None), Mapping)
        and isinstance(metrics.get("guided"), Mapping)
    )


def demo_story(metrics: Mapping[str, Any], control_dt: float = 0.1) -> list[Line]:
    """The demo's story from its metrics (see the module docstring).

    Parameters
    ----------
    metrics : mapping
        ``metrics.json`` of ``sporadic demo``.
    control_dt : float
        Seconds per control step (the observed episode's length is counted in steps).

    Returns
    -------
    list of Line
        Watched, explained, missing link, learned, delivers and the control episode.
    """
    if not is_demo(metrics):
        raise ValueError("metrics are not those of `sporadic demo` (no lift.viterbi / guided)")
    m = metrics
    lines: list[Line] = []
    steps = lookup(m, "lift.steps")
    seconds = Number("lift.steps", steps, fmt_number(steps * control_dt, "seconds"))
    what = "one delivery" if lookup(m, "lift.delivered", False) else "one attempt at a delivery"
    lines.append(Line("watched", (
        f"The imitator watched {what} by another robot, once: ", seconds,
        " of approach ball, lift and approach goal, the demonstrator in view ",
        _n(m, "lift.visible_fraction", "percent"), " of the time.",
    )))
    v = "lift.viterbi"
    lines.append(Line("explained", (
        "With its own skills it explained the approach to the ball (",
        _n(m, f"{v}.recall_B", "percent"), " of those steps) and the approach to the goal (",
        _n(m, f"{v}.recall_G", "percent"), "); agreement with the true skills ",
        _n(m, f"{v}.agreement", "percent"), ".",
    )))
    if lookup(m, f"{v}.link_found", False):
        lines.append(Line("missing link", (
            "It found the lift as a missing link, a stretch none of its skills explains: "
            "overlap (IoU) with the true lift ", _n(m, f"{v}.link_iou", "ratio"), "; ",
            _n(m, f"{v}.n_links", "int"), " missing link(s) in all.",
        )))
    else:
        lines.append(Line("missing link", (
            "It did not find the lift as a missing link (", _n(m, f"{v}.n_links", "int"),
            " missing links, none on the lift).",
        )))
    g = "guided"
    dims = lookup(m, f"{g}.goal_dims", "")
    goal = f" (goal: change {dims})" if dims else ""
    if lookup(m, f"{g}.reached", False):
        lines.append(Line("learned", (
            f"Exploring where the link began{goal}, it learned the missing skill in ",
            _n(m, f"{g}.seconds_to_goal", "seconds"), " of simulated exploration and ",
            _n(m, f"{g}.traces_to_goal", "int"), " tries.",
        )))
    else:
        lines.append(Line("learned", (
            f"It explored where the link began{goal} for ",
            _n(m, f"{g}.seconds_censored", "seconds"), " (", _n(m, f"{g}.traces_spent", "int"),
            " tries) and did not reach the success goal within this budget.",
        )))
    if lookup(m, f"{g}.final_measured", False):
        parts: tuple[str | Number, ...] = (
            "Now it delivers the ball onto the platform itself in ",
            _n(m, f"{g}.final_success", "percent"), " of ",
        )
        if lookup(m, f"{g}.n_final", None) is not None:
            parts += (_n(m, f"{g}.n_final", "int"), " test episodes from fresh starts.")
        else:
            parts += ("its test episodes from fresh starts.",)
        lines.append(Line("delivers", parts))
    else:
        lines.append(Line("delivers", (
            "It cannot deliver the ball yet: task success ", _n(m, f"{g}.final_success",
                                                               "percent"),
            " (no new skill joined its repertoire).",
        )))
    if isinstance(lookup(m, "push.viterbi", None), Mapping):
        false = lookup(m, "push.viterbi.false_link", None)
        if false is not None:
            lines.append(Line("control", (
                "On a control episode (a push, made of skills it has) it reported ",
                Number("push.viterbi.false_link", false,
                       "a false missing link" if false else "no missing link"),
                ".",
            )))
    return lines


def _scalars(metrics: Mapping[str, Any]) -> list[tuple[str, Any]]:
    return [
        (k, v) for k, v in metrics.items()
        if v is None or isinstance(v, bool | int | float) or (isinstance(v, str) and len(v) < 40)
    ]


def metric_story(
    metrics: Mapping[str, Any], keys: Sequence[str] = (), *, limit: int = 12
) -> list[Line]:
    """One line per key number of any run: ``keys`` first, then top-level scalars.

    Examples
    --------
    >>> [ln.text for ln in metric_story({"pi_hat": 3.1412, "samples": 2000})]
    ['3.141', '2,000']
    """
    chosen: list[tuple[str, Any]] = []
    for key in keys:
        value = lookup(metrics, key, None)
        if value is not None and not isinstance(value, Mapping | list):
            chosen.append((key, value))
    for key, value in _scalars(metrics):
        if key not in keys:
            chosen.append((key, value))
    return [Line(k, (Number(k, v, fmt_number(v)),)) for k, v in chosen[:limit]]


def story(metrics: Mapping[str, Any], keys: Sequence[str] = ()) -> list[Line]:
    """The demo's story when ``metrics`` are the demo's, else :func:`metric_story`."""
    return demo_story(metrics) if is_demo(metrics) else metric_story(metrics, keys)
