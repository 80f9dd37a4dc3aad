"""Who a run directory belongs to: its lock, its journal, and what a new run may take over.

A run holds an exclusive ``fcntl.flock`` on ``RUN/.lock`` (:class:`RunLock`) for as long
as it writes; the kernel drops it when the process ends, however it ends, so a second
writer fails at once (:class:`RunDirBusy`) and a dead one never blocks anybody. The lock
file is also the run's journal: one line per path the run wrote or handed out for writing,
and its ctime (bumped by each entry and at exit) is the run's last sign of life.

A new run into a directory first works out what the earlier run there wrote
(:func:`owned`) and calls every other file foreign: with foreign files it refuses unless
forced, and it never deletes them (:func:`take_over`). It removes what the earlier run
wrote, except what the stages check before they use it (content-keyed caches and
checkpoints), so that nothing stale is taken for the new run's.
"""

import contextlib
import errno
import fcntl
import fnmatch
import json
import os
from pathlib import Path
from typing import IO, Any

from sporadic.experiments.atomic import fsync_dir

__all__ = ["RunDirBusy", "RunDirError", "RunLock", "owned", "take_over", "walk"]

META = "meta.json"
COMPLETE = "COMPLETE"
LOCK = ".lock"
LOG = "run.log"
REPORT = "report.html"


class RunDirError(ValueError):
    """A run directory cannot be used as asked; ``str(err)`` is one line fit to print."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(message.split()))


class RunDirBusy(RunDirError):
    """Another live process holds the run directory's lock."""


def walk(root: Path) -> tuple[list[str], list[str]]:
    """Relative paths of the regular files and of the symbolic links under ``root``.

    Links are never followed (``os.walk`` does not descend into linked directories).
    """
    files: list[str] = []
    links: list[str] = []
    for folder, dirs, names in os.walk(root):
        base = Path(folder)
        for name in [*dirs, *names]:
            p = base / name
            if p.is_symlink():
                links.append(str(p.relative_to(root)))
            elif name in names:
                files.append(str(p.relative_to(root)))
    return sorted(files), sorted(links)


def is_ours_hidden(relpath: str) -> bool:
    """The lock, and the temporary files of atomic writes (``.NAME.xxxx.tmpSUFFIX``)."""
    name = Path(relpath).name
    return name == LOCK or (name.startswith(".") and ".tmp" in name)


def read_json_file(path: Path) -> Any:
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
        with os.fdopen(fd, encoding="utf-8") as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return None


def ctime_ns(path: Path) -> int | None:
    try:
        return os.stat(path, follow_symlinks=False).st_ctime_ns
    except OSError:
        return None


def owned(root: Path, files: list[str]) -> set[str] | None:
    """Which of ``files`` (relative to ``root``) the earlier run in ``root`` wrote.

    None when no sporadic run wrote ``root`` (no valid ``meta.json``). A finished run's
    files are those its ``COMPLETE`` lists. An interrupted run (killed, crashed) listed
    nothing, so a file counts as its own only on positive evidence: its path is in the
    run's journal (``.lock``: every path the run wrote or handed out for writing), or the
    file's inode last changed (``st_ctime``, which no copy or ``touch`` can set back) no
    later than the run's last sign of life (the ctime of its ``.lock``, bumped by each
    journal entry and at exit, or of its ``run.log``). A file the user puts into the
    directory after the run died is therefore never the run's, and neither is any file
    the run found there (``meta.json``'s ``foreign``). A nested run directory (a sweep's
    ``runs/TRIAL``) that the run claimed or that started while it was alive is judged
    by the same rules, with its own ``COMPLETE`` and journal.
    """
    meta = read_json_file(root / META)
    if not (isinstance(meta, dict) and "sporadic" in meta and "started_at" in meta):
        return None
    foreign = {str(f) for f in meta.get("foreign", []) if isinstance(f, str)}
    done = read_json_file(root / COMPLETE)
    listed = done.get("files") if isinstance(done, dict) else None
    fixed = {COMPLETE, META, REPORT}
    if isinstance(listed, list):
        theirs = set(map(str, listed)) & set(files)
    else:
        try:
            fd = os.open(root / LOCK, os.O_RDONLY | os.O_NOFOLLOW)
            with os.fdopen(fd, "rb") as fh:
                journal = set(fh.read().decode("utf-8", "surrogateescape").splitlines())
        except OSError:
            journal = set()
        beats = (ctime_ns(root / name) for name in (LOCK, LOG, META))
        alive = max((t for t in beats if t is not None), default=0)

        def ours(rel: str) -> bool:
            t = ctime_ns(root / rel)
            return rel in journal or (t is not None and t <= alive)

        nested = sorted({str(Path(f).parent) for f in files
                         if Path(f).name == META and "/" in f})
        nested = [d for d in nested if not any(d.startswith(o + "/") for o in nested)]
        inside = {f for d in nested for f in files if f.startswith(d + "/")}
        theirs = {f for f in files if f not in inside and ours(f)}
        for d in nested:
            if d not in journal and not ours(f"{d}/{META}"):
                continue
            sub = owned(root / d, [f[len(d) + 1:] for f in files if f.startswith(d + "/")])
            theirs |= {f"{d}/{f}" for f in sub or ()}
    # a report is rebuilt from its run at any time: so are a sweep's trials' (runs/TRIAL)
    reports = {f for f in files if Path(f).name == REPORT and (root / f).with_name(META).is_file()}
    return (theirs - foreign) | (fixed & set(files)) | (reports - foreign)


class RunLock:
    """The exclusive OS lock on ``run/.lock``, and the run's journal kept in that file.

    Raises
    ------
    RunDirBusy
        If another live process holds it (the message names its pid, host and start).
    RunDirError
        If ``.lock`` is a symbolic link.
    """

    def __init__(self, run: Path) -> None:
        self.run = run
        lock = run / LOCK
        while True:
            try:
                fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
            except OSError as err:
                if err.errno == errno.ELOOP:
                    raise RunDirError(
                        f"run directory {str(run)!r}: {LOCK} is a symbolic link; a run "
                        "directory may not hold links (remove it)"
                    ) from None
                raise
            fh = os.fdopen(fd, "r+")
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                fh.close()
                raise RunDirBusy(
                    f"run directory {str(run)!r} is in use by another run{owner(run)}; wait "
                    "for it to end or choose another --out"
                ) from None
            try:
                ino = os.stat(lock, follow_symlinks=False).st_ino
            except FileNotFoundError:
                ino = None
            if ino == os.fstat(fh.fileno()).st_ino:
                break
            fh.close()  # a refused run removed the file we locked: lock the new one
        self._fh: IO[Any] | None = fh

    def restart_journal(self) -> None:
        """Empty the journal (the earlier run's was read by :func:`take_over`)."""
        if self._fh is not None:
            os.ftruncate(self._fh.fileno(), 0)
            os.lseek(self._fh.fileno(), 0, os.SEEK_SET)

    def record(self, relpath: str) -> None:
        """Add ``relpath`` to the journal (which also marks the run alive)."""
        if self._fh is not None:
            os.write(self._fh.fileno(), (relpath + "\n").encode("utf-8", "surrogateescape"))

    def heartbeat(self) -> None:
        """Mark the run alive now: everything it wrote so far counts as its own."""
        if self._fh is not None:
            with contextlib.suppress(OSError):
                os.utime(self._fh.fileno())

    def release(self) -> None:
        """Give the lock up (the OS does it if the process dies)."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None


def owner(run: Path) -> str:
    """`` (pid N on HOST, started T)`` of the run that wrote ``run/meta.json``, or ''."""
    try:
        meta = json.loads((run / META).read_text(encoding="utf-8"))
        return f" (pid {meta['pid']} on {meta['host']}, started {meta['started_at']})"
    except (OSError, ValueError, KeyError, TypeError):
        return ""


def _kept(relpath: str, keep: tuple[str, ...], checkpoints: tuple[str, ...]) -> bool:
    parts = Path(relpath).parts
    return any(fnmatch.fnmatch(part, pat) for part in parts[:-1] for pat in keep) or any(
        fnmatch.fnmatch(parts[-1], pat) for pat in checkpoints)


def take_over(
    run: Path, *, force: bool, resume: bool, keep: tuple[str, ...], checkpoints: tuple[str, ...]
) -> set[str]:
    """Check what ``run`` holds and clear an earlier run's files; returns the foreign ones.

    Parameters
    ----------
    run : Path
        The run directory, locked by the caller.
    force : bool
        Write beside foreign files instead of refusing (they are kept).
    resume : bool
        Keep the earlier run's files too (a sweep resuming); only ``COMPLETE`` goes.
    keep, checkpoints : tuple of str
        Globs of the folders (any part of the path) and the file names a rerun keeps.

    Raises
    ------
    RunDirError
        If ``run`` holds a symbolic link, or foreign files and not ``force``; the
        directory is then left as it was.
    """
    files, links = walk(run)
    if links:
        target = os.readlink(run / links[0])
        raise RunDirError(
            f"run directory {str(run)!r} holds a symbolic link {links[0]} -> {target}"
            f"{f' (and {len(links) - 1} more)' if len(links) > 1 else ''}; sporadic neither "
            "reads nor writes through links in a run directory: remove it"
        )
    files = [f for f in files if not is_ours_hidden(f)]
    earlier = owned(run, files)
    mine = set() if earlier is None else earlier | {
        f for f in files if _kept(f, keep, checkpoints)}
    foreign = set(files) - mine
    if foreign and not force:
        shown = ", ".join(sorted(foreign)[:3]) + (", ..." if len(foreign) > 3 else "")
        what = "a directory holding" if earlier is None else (
            "a run directory of sporadic that holds")
        raise RunDirError(
            f"refusing to write into {str(run)!r}: it is {what} {len(foreign)} "
            f"file(s) no sporadic run wrote ({shown}); choose a new or empty --out, or "
            "pass --force to write beside them (they are kept; files of the same name are "
            "replaced)"
        )
    if resume:
        with contextlib.suppress(FileNotFoundError):
            (run / COMPLETE).unlink()
    else:
        for rel in sorted(mine):
            if not _kept(rel, keep, checkpoints):
                (run / rel).unlink()
    _prune_empty_dirs(run)
    fsync_dir(run)
    return foreign


def _prune_empty_dirs(run: Path) -> None:
    for folder, dirs, names in os.walk(run, topdown=False):
        if Path(folder) != run and not dirs and not names:
            with contextlib.suppress(OSError):
                Path(folder).rmdir()
