"""Atomic file writes: a reader sees the old file or the new one, never half of one.

Every writer goes to a temporary file in the target's directory (``.NAME.xxxx.tmpSUFFIX``),
flushed and fsync'ed, then renamed over the target with :func:`os.replace`, and the
directory is fsync'ed so that the rename survives a crash. A writer killed mid-way leaves
the target as it was (and at most a hidden temporary, which a run directory ignores).

Examples
--------
>>> import tempfile, pathlib
>>> with tempfile.TemporaryDirectory() as tmp:
...     p = atomic_write_json(pathlib.Path(tmp) / "m.json", {"reward": 1.5})
...     json.loads(p.read_text())
{'reward': 1.5}
"""

import contextlib
import json
import math
import os
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import IO, Any

__all__ = [
    "atomic_open",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "json_ready",
]

_UMASK = os.umask(0)
os.umask(_UMASK)


def fsync_dir(path: Path) -> None:
    # The rename is durable only once the directory entry is on disk.
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _temp_in(path: Path) -> tuple[int, Path]:
    # The suffix is kept last so tools that pick a format by extension (savefig) still can.
    fd, tmp = tempfile.mkstemp(
        dir=path.parent, prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}"
    )
    os.fchmod(fd, 0o666 & ~_UMASK)
    return fd, Path(tmp)


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path to write ``path`` through, for writers that want a filename.

    For example ``with atomic_path(p) as tmp: fig.savefig(tmp)``. The temporary name ends
    with the same suffix as ``path``. On a clean exit it is fsync'ed and renamed over
    ``path``; on an exception it is removed.
    """
    path = Path(path)
    fd, tmp = _temp_in(path)
    os.close(fd)
    try:
        yield tmp
        if not tmp.exists():
            raise FileNotFoundError(f"nothing was written to the temporary file {tmp} for {path}")
        with tmp.open("rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise
    fsync_dir(path.parent)


@contextlib.contextmanager
def atomic_open(
    path: str | Path, mode: str = "w", encoding: str | None = "utf-8"
) -> Iterator[IO[Any]]:
    """Open ``path`` for writing so that it appears whole, or not at all.

    Yields a file object on a temporary file beside ``path``; on a clean exit the data is
    flushed, fsync'ed and the temporary file renamed over ``path``. On an exception the
    temporary file is removed and ``path`` is left as it was.

    Parameters
    ----------
    path : path
        Target file; its directory must exist.
    mode : {"w", "wb"}
        Text or binary.
    encoding : str, optional
        Text encoding (ignored in binary mode).
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode must be 'w' or 'wb', got {mode!r}")
    text = {} if mode == "wb" else {"encoding": encoding, "newline": ""}
    with atomic_path(path) as tmp, open(tmp, mode, **text) as fh:
        yield fh


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns ``path``."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise TypeError(f"data must be bytes, got {type(data).__name__}")
    with atomic_open(path, "wb") as fh:
        fh.write(data)
    return Path(path)


def atomic_write_text(path: str | Path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically; returns ``path``."""
    if not isinstance(text, str):
        raise TypeError(f"text must be str, got {type(text).__name__}")
    with atomic_open(path, "w", encoding=encoding) as fh:
        fh.write(text)
    return Path(path)


def json_ready(obj: Any) -> Any:
    """``obj`` with numpy scalars/arrays, tuples, paths and non-finite floats made JSON-safe.

    NaN and infinities become ``None`` (JSON has no such numbers).

    Examples
    --------
    >>> import numpy as np
    >>> json_ready({"a": np.float64(0.5), "b": (1, float("nan")), "c": np.arange(2)})
    {'a': 0.5, 'b': [1, None], 'c': [0, 1]}
    """
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, int):
        return int(obj)
    if isinstance(obj, float):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, Mapping):
        out = {}
        for k, v in obj.items():
            if not isinstance(k, (str, int)):
                raise TypeError(f"JSON keys must be str, got {k!r} ({type(k).__name__})")
            out[str(k)] = json_ready(v)
        return out
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    tolist = getattr(obj, "tolist", None)
    if callable(tolist) and type(obj).__module__ == "numpy":
        return json_ready(tolist())
    raise TypeError(f"cannot write {type(obj).__name__} as JSON: {obj!r:.60}")


def atomic_write_json(path: str | Path, obj: Any) -> Path:
    """Write ``obj`` as indented JSON to ``path`` atomically (see :func:`json_ready`)."""
    text = json.dumps(json_ready(obj), indent=2, allow_nan=False) + "\n"
    return atomic_write_text(path, text)
