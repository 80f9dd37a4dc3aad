"""HTML report of a run directory: config, metrics, tables, figures and videos.

:func:`build_report` discovers what a run wrote (see
:class:`~sporadic.experiments.rundir.RunDir`): ``config.json`` / ``config.toml``,
``metrics.json``, CSV tables at the top level (a sweep's ``summary.csv``...), images in
``figures/`` and videos in ``video/`` with their caption sidecars (``NAME.txt``). The
caller may add sections of markdown-ish text. The report is written atomically as
``RUN/report.html`` and refers to every file by a relative path, so the directory can be
moved or archived as a whole. It has no scripts and no external resources.

Markdown-ish text (:func:`render_markdown`): ``#``/``##``/``###`` headings, paragraphs
separated by blank lines, ``-``/``*`` and ``1.`` lists, fenced code blocks, and inline
``**bold**``, ``*italic*``, ```code``` and ``[text](url)``. Everything else is escaped.
"""

import csv
import datetime as _dt
import html
import json
import re
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any
from urllib.parse import quote

from sporadic.experiments.rundir import RunDir, atomic_write_text

__all__ = ["IMAGE_SUFFIXES", "VIDEO_SUFFIXES", "build_report", "render_markdown"]

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".svg", ".gif", ".webp")
"""Files in ``figures/`` shown as images."""

VIDEO_SUFFIXES = (".mp4", ".webm")
"""Files in ``video/`` shown as videos."""

_VIDEO_TYPES = {".mp4": "video/mp4", ".webm": "video/webm"}
MAX_TABLE_ROWS = 200

_CSS = """
body { font-family: system-ui, sans-serif; margin: 2rem auto; max-width: 72rem;
       padding: 0 1rem; color: #1d2430; background: #ffffff; line-height: 1.45; }
h1 { border-bottom: 3px solid #3b6ea8; padding-bottom: .3rem; }
h2 { margin-top: 2.2rem; color: #2c5282; }
table { border-collapse: collapse; margin: .8rem 0; font-size: .92rem; }
th, td { border: 1px solid #cbd5e0; padding: .25rem .6rem; text-align: left;
         vertical-align: top; }
th { background: #edf2f7; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 1.2rem 0; }
figure img, figure video { max-width: 100%; border: 1px solid #cbd5e0; }
figcaption { font-size: .92rem; color: #4a5568; margin-top: .3rem; }
.status { padding: .5rem .8rem; border-radius: .3rem; display: inline-block; }
.complete { background: #c6f6d5; }
.incomplete { background: #fed7d7; font-weight: bold; }
pre { background: #f7fafc; border: 1px solid #e2e8f0; padding: .6rem; overflow-x: auto; }
code { background: #f7fafc; padding: 0 .2rem; }
.meta { color: #4a5568; font-size: .9rem; }
"""


# ----------------------------------------------------------------------------- markdown

_INLINE_RE = re.compile(
    r"`(?P<code>[^`]+)`"
    r"|\*\*(?P<bold>.+?)\*\*"
    r"|\*(?P<em>[^*\s][^*]*?)\*"
    r"|\[(?P<text>[^\]]+)\]\((?P<url>[^)\s]+)\)"
)
_SAFE_URL_RE = re.compile(r"^(?:https?://|mailto:|#|[^:]*$)", re.IGNORECASE)


def _inline(text: str) -> str:
    out = []
    pos = 0
    for m in _INLINE_RE.finditer(text):
        out.append(html.escape(text[pos : m.start()]))
        if m.group("code") is not None:
            out.append(f"<code>{html.escape(m.group('code'))}</code>")
        elif m.group("bold") is not None:
            out.append(f"<strong>{_inline(m.group('bold'))}</strong>")
        elif m.group("em") is not None:
            out.append(f"<em>{_inline(m.group('em'))}</em>")
        else:
            url = m.group("url")
            if _SAFE_URL_RE.match(url):
                out.append(f'<a href="{html.escape(url)}">{_inline(m.group("text"))}</a>')
            else:
                out.append(html.escape(m.group(0)))
        pos = m.end()
    out.append(html.escape(text[pos:]))
    return "".join(out)


def render_markdown(text: str, heading_level: int = 3) -> str:
    r"""HTML of markdown-ish ``text`` (see the module docstring); all else is escaped.

    Parameters
    ----------
    text : str
        The text.
    heading_level : int
        HTML level of a ``#`` heading (``##`` is one deeper, and so on).

    Examples
    --------
    >>> render_markdown("Saved **3** of `n` <runs>.")
    '<p>Saved <strong>3</strong> of <code>n</code> &lt;runs&gt;.</p>'
    >>> render_markdown("- one\n- two")
    '<ul><li>one</li><li>two</li></ul>'
    """
    if not isinstance(text, str):
        raise TypeError(f"text must be str, got {type(text).__name__}")
    blocks: list[str] = []
    para: list[str] = []
    items: list[str] = []
    list_tag = ""
    lines = text.replace("\r\n", "\n").split("\n")

    def flush() -> None:
        nonlocal list_tag
        if para:
            blocks.append(f"<p>{_inline(' '.join(s.strip() for s in para))}</p>")
            para.clear()
        if items:
            blocks.append(f"<{list_tag}>" + "".join(items) + f"</{list_tag}>")
            items.clear()
            list_tag = ""

    i = 0
    while i < len(lines):
        line = lines[i]
        stripped = line.strip()
        if stripped.startswith("```"):
            flush()
            code = []
            i += 1
            while i < len(lines) and not lines[i].strip().startswith("```"):
                code.append(lines[i])
                i += 1
            blocks.append(f"<pre><code>{html.escape(chr(10).join(code))}</code></pre>")
        elif not stripped:
            flush()
        elif m := re.match(r"(#{1,3})\s+(.*)", stripped):
            flush()
            level = min(6, heading_level + len(m.group(1)) - 1)
            blocks.append(f"<h{level}>{_inline(m.group(2))}</h{level}>")
        elif m := re.match(r"(?:[-*]|(\d+)[.)])\s+(.*)", stripped):
            tag = "ol" if m.group(1) else "ul"
            if para or (items and tag != list_tag):
                flush()
            list_tag = tag
            items.append(f"<li>{_inline(m.group(2))}</li>")
        elif items and line[:1] in (" ", "\t"):
            items[-1] = items[-1][: -len("</li>")] + " " + _inline(stripped) + "</li>"
        else:
            if items:
                flush()
            para.append(stripped)
        i += 1
    flush()
    return "".join(blocks)


# ----------------------------------------------------------------------------- tables


def _fmt(value: Any) -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return format(value, ".6g")
    if isinstance(value, (list, tuple)):
        text = ", ".join(_fmt(v) for v in value)
        return f"[{text if len(text) <= 300 else text[:297] + '...'}]"
    if isinstance(value, Mapping):
        return json.dumps(value, sort_keys=True)[:300]
    return str(value)


def _is_num(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _flatten(obj: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    for key, value in obj.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping) and value:
            out.extend(_flatten(value, name + "."))
        else:
            out.append((name, value))
    return out


def _kv_table(pairs: Sequence[tuple[str, Any]], headers: tuple[str, str]) -> str:
    rows = "".join(
        f"<tr><th>{html.escape(k)}</th>"
        f"<td{' class=num' if _is_num(v) else ''}>{html.escape(_fmt(v))}</td></tr>"
        for k, v in pairs
    )
    head = f"<tr><th>{html.escape(headers[0])}</th><th>{html.escape(headers[1])}</th></tr>"
    return f"<table>{head}{rows}</table>"


def _rows_table(rows: Sequence[Mapping[str, Any]], total: int | None = None) -> str:
    columns: list[str] = []
    for row in rows:
        for key in row:
            if key not in columns:
                columns.append(key)
    head = "<tr>" + "".join(f"<th>{html.escape(str(c))}</th>" for c in columns) + "</tr>"
    body = "".join(
        "<tr>"
        + "".join(
            f"<td{' class=num' if _is_num(row.get(c)) else ''}>{html.escape(_fmt(row.get(c)))}</td>"
            for c in columns
        )
        + "</tr>"
        for row in rows
    )
    note = ""
    if total is not None and total > len(rows):
        note = f"<p class=meta>First {len(rows)} of {total} rows.</p>"
    return f"<table>{head}{body}</table>{note}"


def _is_records(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, Mapping) for v in value)


def _metrics_html(metrics: Mapping[str, Any]) -> str:
    scalars: list[tuple[str, Any]] = []
    tables: list[tuple[str, list[Mapping[str, Any]]]] = []
    for key, value in _flatten(metrics):
        if _is_records(value):
            tables.append((key, value))
        else:
            scalars.append((key, value))
    parts = []
    if scalars:
        parts.append(_kv_table(scalars, ("metric", "value")))
    for key, rows in tables:
        parts.append(f"<h3>{html.escape(key)}</h3>")
        parts.append(_rows_table(rows[:MAX_TABLE_ROWS], len(rows)))
    return "".join(parts)


def _read_csv(path: Path) -> tuple[list[dict[str, Any]], int]:
    with path.open(newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        rows: list[dict[str, Any]] = []
        total = 0
        for row in reader:
            total += 1
            if len(rows) < MAX_TABLE_ROWS:
                rows.append({k: _number(v) for k, v in row.items()})
    return rows, total


def _number(text: str | None) -> Any:
    if text is None or text == "":
        return None
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


# ----------------------------------------------------------------------------- media


def _rel(run: Path, path: Path) -> str:
    return quote(path.relative_to(run).as_posix())


def _caption(path: Path, captions: Mapping[str, str]) -> str:
    for key in (path.name, path.stem):
        if key in captions:
            return captions[key]
    sidecar = path.with_suffix(".txt")
    if sidecar.is_file():
        return sidecar.read_text(encoding="utf-8").strip()
    return path.stem.replace("_", " ").replace("-", " ")


def _media(folder: Path, suffixes: Iterable[str]) -> list[Path]:
    if not folder.is_dir():
        return []
    wanted = tuple(suffixes)
    return sorted(
        p
        for p in folder.iterdir()
        if p.is_file() and p.suffix.lower() in wanted and not p.name.startswith(".")
    )


def _read_json(path: Path) -> Any:
    try:
        with path.open(encoding="utf-8") as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return None


# ----------------------------------------------------------------------------- report


def build_report(
    run_dir: str | Path,
    *,
    title: str | None = None,
    sections: Sequence[tuple[str, str]] | Mapping[str, str] = (),
    captions: Mapping[str, str] | None = None,
    filename: str = "report.html",
) -> Path:
    """Write the HTML report of run directory ``run_dir``; returns its path.

    Parameters
    ----------
    run_dir : path
        A run directory (see :class:`~sporadic.experiments.rundir.RunDir`).
    title : str, optional
        Page title; default ``"Run <directory name>"``.
    sections : sequence of (heading, text), or mapping heading -> text
        Extra sections of markdown-ish text, placed after the status line.
    captions : mapping, optional
        Captions by media file name or stem; they win over sidecar ``NAME.txt`` files.
    filename : str
        Name of the report file inside ``run_dir``.

    Returns
    -------
    Path
        ``run_dir / filename``.
    """
    run = Path(run_dir)
    if not run.is_dir():
        raise FileNotFoundError(f"run directory {str(run)!r} does not exist")
    if "/" in filename or "\\" in filename or not filename.endswith(".html"):
        raise ValueError(f"filename must be a plain name ending in .html, got {filename!r}")
    caps = dict(captions or {})
    section_items = list(sections.items()) if isinstance(sections, Mapping) else list(sections)
    for item in section_items:
        if not (
            isinstance(item, tuple) and len(item) == 2 and all(isinstance(s, str) for s in item)
        ):
            raise TypeError(f"sections must be (heading, text) pairs of strings, got {item!r}")
    opened = RunDir.open(run)
    title = title if title is not None else f"Run {run.resolve().name}"
    body: list[str] = [f"<h1>{html.escape(title)}</h1>"]

    meta = _read_json(run / RunDir.META) or {}
    if opened.is_complete:
        done = _read_json(run / RunDir.COMPLETE) or {}
        status = f"Complete ({html.escape(str(done.get('completed_at', '')))})"
        body.append(f'<p class="status complete">{status}</p>')
    else:
        body.append(
            '<p class="status incomplete">Incomplete: this run has no COMPLETE marker; it was '
            "interrupted or is still running, so its results are not to be trusted.</p>"
        )
    if isinstance(meta, Mapping) and meta:
        bits = [f"{k}: {meta[k]}" for k in ("started_at", "host", "sporadic") if k in meta]
        argv = meta.get("argv")
        if isinstance(argv, list) and argv:
            bits.append("command: " + " ".join(str(a) for a in argv))
        body.append(f"<p class=meta>{html.escape(' · '.join(bits))}</p>")

    for heading, text in section_items:
        body.append(f"<section><h2>{html.escape(heading)}</h2>{render_markdown(text)}</section>")

    metrics = _read_json(run / RunDir.METRICS)
    if isinstance(metrics, Mapping) and metrics:
        body.append(f'<section id="metrics"><h2>Metrics</h2>{_metrics_html(metrics)}</section>')

    csvs = sorted(p for p in run.glob("*.csv") if p.is_file())
    for path in csvs:
        rows, total = _read_csv(path)
        body.append(
            f'<section class="csv"><h2>{html.escape(path.name)}</h2>'
            f"{_rows_table(rows, total)}</section>"
        )

    figures = _media(run / RunDir.FIGURES, IMAGE_SUFFIXES)
    if figures:
        body.append('<section id="figures"><h2>Figures</h2>')
        for path in figures:
            cap = html.escape(_caption(path, caps))
            body.append(
                f'<figure><img src="{_rel(run, path)}" alt="{cap}">'
                f"<figcaption>{cap}</figcaption></figure>"
            )
        body.append("</section>")

    videos = _media(run / RunDir.VIDEO, VIDEO_SUFFIXES)
    if videos:
        body.append('<section id="videos"><h2>Videos</h2>')
        for path in videos:
            cap = html.escape(_caption(path, caps))
            src = _rel(run, path)
            body.append(
                f'<figure><video controls preload="metadata" src="{src}">'
                f'<source src="{src}" type="{_VIDEO_TYPES[path.suffix.lower()]}">'
                f'<a href="{src}">{html.escape(path.name)}</a></video>'
                f"<figcaption>{cap}</figcaption></figure>"
            )
        body.append("</section>")

    config = _read_json(run / RunDir.CONFIG_JSON)
    if isinstance(config, Mapping) and config:
        body.append(
            '<section id="config"><h2>Config</h2>'
            f"{_kv_table(_flatten(config), ('field', 'value'))}</section>"
        )
    elif (run / RunDir.CONFIG_TOML).is_file():
        text = (run / RunDir.CONFIG_TOML).read_text(encoding="utf-8")
        body.append(f'<section id="config"><h2>Config</h2><pre>{html.escape(text)}</pre></section>')

    made = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    body.append(f"<p class=meta>Report written {made}.</p>")
    page = (
        "<!DOCTYPE html>\n<html lang=en><head><meta charset=utf-8>"
        '<meta name=viewport content="width=device-width, initial-scale=1">'
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>\n"
        + "\n".join(body)
        + "\n</body></html>\n"
    )
    return atomic_write_text(run / filename, page)
