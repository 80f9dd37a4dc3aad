"""HTML report of a run directory: the story first, then figures, tables, config, provenance.

:func:`build_report` discovers what a run wrote (see
:class:`~sporadic.experiments.rundir.RunDir`): ``config.json`` / ``config.toml``,
``metrics.json``, CSV tables at the top level (a sweep's ``summary.csv``...), images in
``figures/`` and videos in ``video/`` with their caption sidecars (``NAME.txt``). The page
reads from the top down as a researcher wants it:

1. a *summary* block: what was done and the headline numbers in words
   (:mod:`sporadic.report.story`; for ``sporadic demo`` the experiment's story); every
   number carries ``data-key`` (its dotted key in ``metrics.json``) and ``data-value``;
2. Fig. 5 (figures named ``fig5*``), then the learning curve (``learning_curve*``) and the
   videos (each with a poster: its first meaningful frame, shown before it plays, drawn
   into the page), then the other figures;
3. the caller's sections of markdown-ish text (:func:`render_markdown`);
4. the detailed numbers as tables with rows and columns (:mod:`sporadic.report.tables`),
   each metric explained in one line, and the run's CSV tables;
5. the config, and the provenance last: status, command, versions, commit, host.

A sweep's directory gets the sweep's page instead (:mod:`sporadic.report.sweep`: the
per-condition table with confidence intervals, the curves with bands over seeds, a link to
each trial's report).

The report is written atomically as ``RUN/report.html`` and refers to every file by a
relative path, so the directory can be moved or archived as a whole. It has no scripts and
no external resources.
"""

import base64
import csv
import datetime as _dt
import html
import io
import json
import warnings
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any
from urllib.parse import quote

from sporadic.experiments.rundir import RunDir, RunDirError, atomic_write_text
from sporadic.report.markdown import render_markdown
from sporadic.report.story import Line, Number, is_demo
from sporadic.report.story import story as _story
from sporadic.report.tables import Table, metric_tables

__all__ = ["IMAGE_SUFFIXES", "VIDEO_SUFFIXES", "build_report", "render_markdown"]

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".svg", ".gif", ".webp")
"""Files in ``figures/`` shown as images."""

VIDEO_SUFFIXES = (".mp4", ".webm")
"""Files in ``video/`` shown as videos."""

LEAD_FIGURES = ("fig5", "learning_curve")
"""Name prefixes of the figures shown right after the summary, in this order."""

LEAD_VIDEOS = ("delivery", "recognition")
"""Name prefixes of the videos shown with the learning curve, in this order."""

_VIDEO_TYPES = {".mp4": "video/mp4", ".webm": "video/webm"}
MAX_TABLE_ROWS = 200

_CSS = """
body { font-family: system-ui, sans-serif; margin: 1rem auto; max-width: 74rem;
       padding: 0 1rem; color: #1d2430; background: #ffffff; line-height: 1.4; }
h1 { border-bottom: 3px solid #3b6ea8; padding-bottom: .2rem; margin: .4rem 0 .6rem;
     font-size: 1.6rem; }
h2 { margin-top: 2rem; color: #2c5282; }
h3 { margin: 1rem 0 .2rem; font-size: 1rem; }
#summary { background: #f4f8fc; border: 1px solid #bcd0e6; border-radius: .4rem;
           padding: .5rem 1rem .6rem; }
#summary h2 { margin: .2rem 0 .4rem; font-size: 1.15rem; }
#summary .what { margin: 0 0 .4rem; }
#summary ol { margin: 0; padding-left: 0; list-style: none; }
#summary li { margin: .15rem 0; display: grid; grid-template-columns: 7.5rem 1fr; }
#summary .label { font-weight: 600; color: #2c5282; }
#summary .num { font-weight: 700; }
.cards { display: flex; gap: .6rem; flex-wrap: wrap; margin: .3rem 0 .5rem; }
.card { background: #fff; border: 1px solid #bcd0e6; border-radius: .3rem;
        padding: .2rem .7rem; }
.card b { font-size: 1.25rem; color: #1a365d; display: block; }
.card .cap { font-size: .8rem; color: #4a5568; }
table { border-collapse: collapse; margin: .4rem 0; font-size: .9rem; }
th, td { border: 1px solid #cbd5e0; padding: .2rem .55rem; text-align: left;
         vertical-align: top; }
th { background: #edf2f7; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
.tables { display: flex; flex-wrap: wrap; gap: 0 2rem; }
.tables > div { max-width: 34rem; }
p.help { margin: 0; font-size: .88rem; color: #4a5568; }
ul.notes { font-size: .85rem; color: #4a5568; margin: .2rem 0; }
figure { margin: 1rem 0; }
figure img, figure video { max-width: 100%; border: 1px solid #cbd5e0; }
#fig5 { margin: .7rem 0 0; }
figcaption { font-size: .9rem; color: #4a5568; margin-top: .2rem; }
.row { display: flex; flex-wrap: wrap; gap: 1rem; align-items: flex-start; }
.row figure { flex: 1 1 30rem; margin: .5rem 0; }
.status { padding: .3rem .7rem; border-radius: .3rem; display: inline-block; }
.complete { background: #c6f6d5; }
.incomplete { background: #fed7d7; font-weight: bold; }
pre { background: #f7fafc; border: 1px solid #e2e8f0; padding: .6rem; overflow-x: auto; }
code { background: #f7fafc; padding: 0 .2rem; }
.meta { color: #4a5568; font-size: .9rem; }
"""


# ----------------------------------------------------------------------------- values


def _fmt(value: Any) -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return format(value, ".4g")
    if isinstance(value, (list, tuple)):
        text = ", ".join(_fmt(v) for v in value)
        return f"[{text if len(text) <= 300 else text[:297] + '...'}]"
    if isinstance(value, Mapping):
        return json.dumps(value, sort_keys=True)[:300]
    return str(value)


def _is_num(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _td(value: Any) -> str:
    return f"<td{' class=num' if _is_num(value) else ''}>{html.escape(_fmt(value))}</td>"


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
    rows = "".join(f"<tr><th>{html.escape(k)}</th>{_td(v)}</tr>" for k, v in pairs)
    head = f"<tr><th>{html.escape(headers[0])}</th><th>{html.escape(headers[1])}</th></tr>"
    return f"<table>{head}{rows}</table>"


def _rows_table(rows: Sequence[Mapping[str, Any]], total: int | None = None) -> str:
    columns: list[str] = []
    for row in rows:
        columns.extend(k for k in row if k not in columns)
    head = "<tr>" + "".join(f"<th>{html.escape(str(c))}</th>" for c in columns) + "</tr>"
    body = "".join("<tr>" + "".join(_td(row.get(c)) for c in columns) + "</tr>" for row in rows)
    note = ""
    if total is not None and total > len(rows):
        note = f"<p class=meta>First {len(rows)} of {total} rows.</p>"
    return f"<table>{head}{body}</table>{note}"


def _table_html(table: Table) -> str:
    head = "<tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in table.columns) + "</tr>"
    body = []
    for row in table.rows[:MAX_TABLE_ROWS]:
        label, *cells = row
        body.append(f"<tr><th>{html.escape(_fmt(label))}</th>"
                    + "".join(_td(c) for c in cells) + "</tr>")
    note = ""
    if len(table.rows) > MAX_TABLE_ROWS:
        note = f"<p class=meta>First {MAX_TABLE_ROWS} of {len(table.rows)} rows.</p>"
    helps = f"<p class=help>{html.escape(table.help)}</p>" if table.help else ""
    notes = ""
    if table.notes:
        notes = "<ul class=notes>" + "".join(
            f"<li>{html.escape(n)}</li>" for n in table.notes) + "</ul>"
    return (f"<div><h3>{html.escape(table.title)}</h3>{helps}<table>{head}{''.join(body)}"
            f"</table>{note}{notes}</div>")


def _read_csv(run: RunDir, path: Path) -> tuple[list[dict[str, Any]], int]:
    with io.StringIO(run.read_text(path), newline="") as fh:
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


def _read_json(run: RunDir, name: str, problems: list[str] | None = None) -> Any:
    """JSON file ``name`` of the run; None if missing, or unreadable (noted in ``problems``)."""
    if not (run.path / name).exists() and not (run.path / name).is_symlink():
        return None
    try:
        return run.read_json(name)
    except (OSError, RunDirError) as err:
        if problems is not None:
            problems.append(str(err))
        return None


# ----------------------------------------------------------------------------- summary


def _number_html(n: Number) -> str:
    value = html.escape(json.dumps(n.value))
    return (f'<span class=num data-key="{html.escape(n.key)}" data-value="{value}">'
            f"{html.escape(n.text)}</span>")


def _line_html(line: Line) -> str:
    text = "".join(html.escape(p) if isinstance(p, str) else _number_html(p) for p in line.parts)
    return f"<li><span class=label>{html.escape(line.label)}</span><span>{text}</span></li>"


_CARDS = (  # the demo's key figures: (label of the story line, which of its numbers, caption)
    ("explained", -1, "of the skills explained"),
    ("missing link", 0, "lift found: IoU"),
    ("learned", 0, "of exploration"),
    ("delivers", 0, "delivered by itself"),
)


def _summary_html(metrics: Any, what: str | None, status: str, keys: Sequence[str]) -> str:
    parts = ['<section id="summary"><h2>Summary</h2>', status]
    if what:
        parts.append(f"<p class=what>{html.escape(what)}</p>")
    if isinstance(metrics, Mapping) and metrics:
        lines = _story(metrics, keys)
        if is_demo(metrics):
            by_label = {ln.label: ln for ln in lines}
            cards = []
            for label, k, caption in _CARDS:
                nums = by_label[label].numbers if label in by_label else []
                if nums:
                    cards.append(f"<div class=card><b>{_number_html(nums[k])}</b>"
                                 f"<span class=cap>{html.escape(caption)}</span></div>")
            parts.append(f"<div class=cards>{''.join(cards)}</div>")
        parts.append("<ol>" + "".join(_line_html(ln) for ln in lines) + "</ol>")
    else:
        parts.append("<p>This run wrote no metrics.</p>")
    parts.append("</section>")
    return "".join(parts)


# ----------------------------------------------------------------------------- media


def _rel(run: Path, path: Path) -> str:
    return quote(path.relative_to(run).as_posix())


def _caption(path: Path, captions: Mapping[str, str]) -> str:
    for key in (path.name, path.stem):
        if key in captions:
            return captions[key]
    sidecar = path.with_suffix(".txt")
    if sidecar.is_file() and not sidecar.is_symlink():  # never a link's target
        return sidecar.read_text(encoding="utf-8").strip()
    return path.stem.replace("_", " ").replace("-", " ")


def _media(run: RunDir, folder: str, suffixes: Iterable[str]) -> list[Path]:
    wanted = tuple(suffixes)
    return [p for p in run.files(folder) if p.suffix.lower() in wanted]


def _lead(paths: list[Path], prefixes: Sequence[str]) -> tuple[list[Path], list[Path]]:
    """(``paths`` whose names start with one of ``prefixes``, in that order; the rest)."""
    lead = [p for pre in prefixes for p in paths if p.stem.startswith(pre)]
    return lead, [p for p in paths if p not in lead]


def _img(run: Path, path: Path, caps: Mapping[str, str], ident: str = "") -> str:
    cap = html.escape(_caption(path, caps))
    attr = f' id="{ident}"' if ident else ""
    return (f'<figure{attr}><img src="{_rel(run, path)}" alt="{cap}">'
            f"<figcaption>{cap}</figcaption></figure>")


def _poster(path: Path) -> str:
    """`` poster="data:..."``: the video's first meaningful frame, shown before it plays."""
    from sporadic.report.videos import poster_png

    try:
        data = poster_png(path)
    except (OSError, ValueError) as err:
        warnings.warn(f"no poster for {path.name}: {err}", RuntimeWarning, stacklevel=2)
        return ""
    return f' poster="data:image/png;base64,{base64.b64encode(data).decode("ascii")}"'


def _video(run: Path, path: Path, caps: Mapping[str, str]) -> str:
    cap = html.escape(_caption(path, caps))
    src = _rel(run, path)
    return (f'<figure><video controls preload="metadata"{_poster(path)} src="{src}">'
            f'<source src="{src}" type="{_VIDEO_TYPES[path.suffix.lower()]}">'
            f'<a href="{src}">{html.escape(path.name)}</a></video>'
            f"<figcaption>{cap}</figcaption></figure>")


# ----------------------------------------------------------------------------- provenance


def _provenance_html(run: Path, meta: Any, status: str) -> str:
    rows: list[tuple[str, Any]] = [("status", None)]
    if isinstance(meta, Mapping):
        argv = meta.get("argv")
        if isinstance(argv, list) and argv:
            rows.append(("command", " ".join(str(a) for a in argv)))
        for key in ("started_at", "host", "sporadic", "python", "commit", "SPORADIC_KERNEL"):
            if key in meta:
                rows.append((key, meta[key]))
        if "commit" not in meta:
            rows.append(("commit", "not recorded (run from outside a git checkout?)"))
        packages = meta.get("packages")
        if isinstance(packages, Mapping):
            rows.append(("packages", ", ".join(f"{k} {v}" for k, v in packages.items())))
    body = "".join(
        f"<tr><th>{html.escape(k)}</th><td>{status if k == 'status' else html.escape(_fmt(v))}"
        "</td></tr>" for k, v in rows
    )
    made = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    return (f'<section id="provenance"><h2>Provenance</h2><table>{body}</table>'
            f"<p class=meta>Report written {made} from {html.escape(run.resolve().name)}/.</p>"
            "</section>")


# ----------------------------------------------------------------------------- report


def build_report(
    run_dir: str | Path,
    *,
    title: str | None = None,
    what: str | None = None,
    key_metrics: Sequence[str] = (),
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
    what : str, optional
        One sentence on what the run did, shown at the top of the summary.
    key_metrics : sequence of str
        Dotted keys of the numbers the summary shows first (a demo run tells its story).
    sections : sequence of (heading, text), or mapping heading -> text
        Extra sections of markdown-ish text, placed after the figures.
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
    from sporadic.report.sweep import build_sweep_report
    from sporadic.report.sweep_data import is_sweep

    if is_sweep(run) and RunDir.open(run).is_run_dir:
        return build_sweep_report(run, title=title, filename=filename)
    caps = dict(captions or {})
    section_items = list(sections.items()) if isinstance(sections, Mapping) else list(sections)
    for item in section_items:
        if not (
            isinstance(item, tuple) and len(item) == 2 and all(isinstance(s, str) for s in item)
        ):
            raise TypeError(f"sections must be (heading, text) pairs of strings, got {item!r}")
    opened = RunDir.open(run)
    if not opened.is_run_dir:
        raise RunDirError(
            f"{str(run)!r} is not a run directory (no meta.json written by sporadic); "
            "the report is written only into run directories"
        )
    title = title if title is not None else f"Run {run.resolve().name}"
    problems: list[str] = []
    meta = _read_json(opened, RunDir.META, problems) or {}
    metrics = _read_json(opened, RunDir.METRICS, problems)

    if opened.is_complete:
        done = _read_json(opened, RunDir.COMPLETE) or {}
        status = (f'<span class="status complete">Complete '
                  f"({html.escape(str(done.get('completed_at', '')))})</span>")
        top_status = ""
    else:
        status = (
            '<span class="status incomplete">Incomplete: this run has no COMPLETE marker; it was '
            "interrupted or is still running, so its results are not to be trusted.</span>"
        )
        top_status = f"<p>{status}</p>"
    body = [f"<h1>{html.escape(title)}</h1>",
            _summary_html(metrics, what, top_status, key_metrics)]

    figures = _media(opened, RunDir.FIGURES, IMAGE_SUFFIXES)
    videos = _media(opened, RunDir.VIDEO, VIDEO_SUFFIXES)
    lead_figs, figures = _lead(figures, LEAD_FIGURES)
    lead_vids, videos = _lead(videos, LEAD_VIDEOS)
    fig5 = [p for p in lead_figs if p.stem.startswith("fig5")]
    for k, path in enumerate(fig5):
        body.append(_img(run, path, caps, "fig5" if k == 0 else ""))
    rest = [p for p in lead_figs if p not in fig5]
    if rest or lead_vids:
        body.append('<section id="learning" class=row>'
                    + "".join(_img(run, p, caps) for p in rest)
                    + "".join(_video(run, p, caps) for p in lead_vids) + "</section>")
    if videos:
        body.append('<section id="videos"><h2>Videos</h2><div class=row>'
                    + "".join(_video(run, p, caps) for p in videos) + "</div></section>")
    if figures:
        body.append('<section id="figures"><h2>Figures</h2>'
                    + "".join(_img(run, p, caps) for p in figures) + "</section>")

    for heading, text in section_items:
        body.append(f"<section><h2>{html.escape(heading)}</h2>{render_markdown(text)}</section>")

    if isinstance(metrics, Mapping) and metrics:
        tables = metric_tables(metrics)
        body.append('<section id="metrics"><h2>Numbers in detail</h2><div class=tables>'
                    + "".join(_table_html(t) for t in tables) + "</div></section>")

    for path in (p for p in opened.files() if p.suffix == ".csv"):
        rows, total = _read_csv(opened, path)
        body.append(
            f'<section class="csv"><h2>{html.escape(path.name)}</h2>'
            f"{_rows_table(rows, total)}</section>"
        )

    config = _read_json(opened, RunDir.CONFIG_JSON, problems)
    if isinstance(config, Mapping) and config:
        body.append(
            '<section id="config"><h2>Config</h2>'
            f"{_kv_table(_flatten(config), ('field', 'value'))}</section>"
        )
    elif RunDir.CONFIG_TOML in {p.name for p in opened.files()}:
        text = opened.read_text(RunDir.CONFIG_TOML)
        body.append(f'<section id="config"><h2>Config</h2><pre>{html.escape(text)}</pre></section>')

    problems += [f"skipped the symbolic link {rel} (a run directory's files are never read "
                 "through links)" for rel in opened.links()]
    return _write_page(opened, filename, title, body, problems,
                      _provenance_html(run, meta, status))


def _write_page(opened: RunDir, filename: str, title: str, body: list[str],
               problems: Sequence[str], provenance: str, css: str = "") -> Path:
    """Write the page: ``body`` after the title, the unreadable files, the provenance last."""
    if problems:
        # never dropped in silence: at the top of the page, and as a warning
        items = "".join(f"<li>{html.escape(p)}</li>" for p in problems)
        body.insert(1, f'<section class="status incomplete"><h2>Unreadable files</h2>'
                       f"<ul>{items}</ul></section>")
        for p in problems:
            warnings.warn(f"report of {opened.path}: {p}", RuntimeWarning, stacklevel=3)
    page = (
        "<!DOCTYPE html>\n<html lang=en><head><meta charset=utf-8>"
        '<meta name=viewport content="width=device-width, initial-scale=1">'
        f"<title>{html.escape(title)}</title><style>{_CSS}{css}</style></head><body>\n"
        + "\n".join([*body, provenance])
        + "\n</body></html>\n"
    )
    return atomic_write_text(opened.child(filename), page)
