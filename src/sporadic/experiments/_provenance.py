"""Where a run came from: the ``meta.json`` a run directory starts with.

When, on which host and process, with which command line, Python, sporadic version, git
commit of the running source and versions of the packages the numbers depend on.
"""

import datetime as _dt
import importlib.metadata
import os
import platform
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any


def now() -> str:
    """The current UTC time, ISO 8601 to the second."""
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def run_meta(run_id: str, foreign: set[str]) -> dict[str, Any]:
    """The ``meta.json`` of a run starting now in this process.

    ``foreign``: the files that were in the directory before the run and are not its own
    (written beside with ``--force``); a later run never takes them for this one's.
    """
    return {
        "run_id": run_id,
        "started_at": now(),
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "argv": list(sys.argv),
        "python": platform.python_version(),
        "sporadic": _version(),
        "commit": _commit(),
        "packages": _package_versions(),
        # recognize(kernel="auto") reads it; numba (in "packages") decides otherwise
        "SPORADIC_KERNEL": os.environ.get("SPORADIC_KERNEL"),
        "foreign": sorted(foreign),
    }


_PACKAGES = ("numpy", "scipy", "scikit-learn", "mujoco", "gymnasium", "numba", "ray")


def _package_versions() -> dict[str, str | None]:
    """Installed versions of the packages a run's numbers depend on (None: not installed)."""
    out: dict[str, str | None] = {}
    for name in _PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def _commit(src: Path | None = None) -> str | None:
    """The git commit of the running sporadic source, or None outside a git checkout.

    ``+dirty``: tracked files changed. ``src``: the folder to ask (default: this module's).
    """
    src = Path(__file__).resolve().parent if src is None else src
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=src, capture_output=True,
                              text=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=src, capture_output=True, text=True, timeout=10,
                               check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return f"{head}+dirty" if dirty else head


def _version() -> str:
    try:
        from sporadic import __version__
    except ImportError:  # pragma: no cover - the package always has one
        return "unknown"
    return __version__
