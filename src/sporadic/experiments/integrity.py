"""Inputs a stage reads from another run: finished, reached without a link, not corrupt.

A stage that reads another run's output (``learn-skills`` the traces of ``explore``,
``learn-strategy`` the skills) checks, when its config is built, that the run finished
(a valid ``COMPLETE``: :func:`finished_input`) and that every file loads whole
(:func:`load_checked`, which first tests each ``.npz``'s zip checksums with
:func:`check_archives`). A failure is ONE line naming the file and the fix.
"""

import zipfile
from pathlib import Path
from typing import Any

from sporadic.experiments._ownership import RunDirError

__all__ = ["CORRUPT_ERRORS", "check_archives", "finished_input", "load_checked"]

CORRUPT_ERRORS: tuple[type[BaseException], ...] = (
    OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile,
)
"""What loading a truncated or corrupt ``.npz``/``.json`` file raises."""


def load_checked(load: Any, path: str | Path, what: str, fix: str) -> Any:
    """``load(path)``, or one line naming the file if it is truncated or corrupt.

    Parameters
    ----------
    load : callable
        Reads the file (``Traces.load``, ``json.loads(Path.read_text)``...).
    path : path
        The file.
    what : str
        The config field or input it is for (``"traces"``), named first in the message.
    fix : str
        What the user can do (``"run explore again"``).

    Raises
    ------
    RunDirError
        ``"{what}: '{path}' is truncated or corrupt (BadZipFile: ...); {fix}"``.
    """
    try:
        check_archives(path)
        return load(path)
    except CORRUPT_ERRORS as err:
        detail = " ".join(f"{type(err).__name__}: {err}".split())
        detail = detail if len(detail) <= 160 else detail[:157] + "..."
        raise RunDirError(
            f"{what}: {str(path)!r} is truncated or corrupt ({detail}); {fix}"
        ) from None


def check_archives(path: str | Path) -> None:
    """Check the zip checksums of ``path`` (an ``.npz``) or of every ``.npz`` under a folder.

    Run before ``np.load``, which leaks its open file when it meets a broken archive.

    Raises
    ------
    zipfile.BadZipFile
        Naming the archive (and the member) that is truncated or corrupt.
    """
    p = Path(path)
    archives = sorted(p.rglob("*.npz")) if p.is_dir() else [p] if p.suffix == ".npz" else []
    for archive in archives:
        try:
            with zipfile.ZipFile(archive) as zf:
                bad = zf.testzip()
        except zipfile.BadZipFile as err:
            raise zipfile.BadZipFile(f"{archive.name}: {err}") from None
        if bad is not None:
            raise zipfile.BadZipFile(f"{archive.name}: member {bad} fails its CRC check")


def finished_input(path: str | Path, what: str) -> Path:
    """``path``, checked as the output of a finished run when it lies in a run directory.

    A run directory (or a file up to two levels inside one, ``RUN/models/x.npz``) must hold
    a valid ``COMPLETE`` and the file must be reached without a symbolic link inside it.

    Raises
    ------
    RunDirError
        One line naming ``what`` and the run that is not finished.
    """
    from sporadic.experiments.rundir import RunDir

    p = Path(path).absolute()
    for root in (p, *list(p.parents)[:2]):
        run = RunDir.open(root) if root.is_dir() else None
        if run is not None and run.is_run_dir:
            if not run.is_complete:
                raise RunDirError(
                    f"{what}: {str(root)!r} is an unfinished run (no valid COMPLETE: it was "
                    "interrupted or is still running); run it again or wait for it to finish"
                )
            return p if root == p else run.child(p.relative_to(root))
    return p
