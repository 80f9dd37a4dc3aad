"""The report's matplotlib plumbing: pyplot on the Agg canvas, PNGs written atomically."""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Any

__all__ = ["png_bytes", "pyplot", "save_png"]


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_png(fig: Any, path: str | os.PathLike[str], **savefig: Any) -> Path:
    """Write ``fig`` to ``path`` as a PNG atomically (parents created), then close it."""
    from sporadic.experiments.rundir import atomic_path

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        with atomic_path(out) as tmp:
            fig.savefig(tmp, format="png", **savefig)
    finally:
        pyplot().close(fig)
    return out


def png_bytes(fig: Any, **savefig: Any) -> bytes:
    """``fig`` as PNG bytes (for a page that holds its figures inline), then close it."""
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", **savefig)
    finally:
        pyplot().close(fig)
    return buf.getvalue()
