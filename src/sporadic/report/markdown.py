"""Markdown-ish text to HTML, everything else escaped (the report's free-text sections).

``#``/``##``/``###`` headings, paragraphs separated by blank lines, ``-``/``*`` and ``1.``
lists, fenced code blocks, and inline ``**bold**``, ``*italic*``, ```code``` and
``[text](url)`` (only http(s), mailto, anchors and relative links).
"""

import html
import re

__all__ = ["render_markdown"]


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
