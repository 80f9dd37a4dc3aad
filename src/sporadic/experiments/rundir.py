"""Run directories: one folder per run, written atomically, trusted only when complete.

Layout of a run directory::

    RUN/
      meta.json        when, where and how the run was started
      config.toml      the full resolved config (human-readable; loads with resolve_config)
      config.json      the same, exactly (keeps None values, which TOML cannot)
      metrics.json     the run's numbers
      run.log          the run's log (also shown on the console)
      figures/         PNG figures, each with an optional caption sidecar NAME.txt
      video/           MP4 videos, each with an optional caption sidecar NAME.txt
      models/          learned models
      COMPLETE         written last; a run without it was interrupted and is not trusted
      .lock            held (an OS file lock) by the run writing the directory

A run directory belongs to one run at a time. :class:`RunDir` takes an exclusive
``fcntl.flock`` on ``.lock`` before it touches anything, so a second writer (a second run or
sweep with the same ``--out``) fails at once with :class:`RunDirBusy`; the kernel drops the
lock when the process ends, however it ends. A directory that holds files no sporadic run
wrote is refused (:class:`RunDirError`) unless ``force=True`` (``--force``), which writes
beside them and never deletes them. A rerun into an earlier run's directory starts clean:
the files that run wrote are removed first, so nothing stale is taken for the new run's;
only state the stages check before they use it stays: content-keyed caches
(:data:`RunDir.KEEP`) and checkpoints (:data:`RunDir.CHECKPOINTS`, which a stage resumes
from only when they match its config). ``COMPLETE`` lists
the files the run wrote and is written only by the run that holds the lock.

Nothing follows a link out of a run directory: a directory holding a symbolic link is
refused, and every path a :class:`RunDir` reads or writes is checked to be a plain path
inside it (no link on the way, nothing resolving outside).

Every file is written atomically: to a temporary file in the same directory, flushed and
fsync'ed, then renamed over the target with :func:`os.replace`. A reader therefore sees
either the old file or the new one, never half of one, even if the writer is killed.

Examples
--------
>>> import tempfile, pathlib
>>> with tempfile.TemporaryDirectory() as tmp:
...     with RunDir(pathlib.Path(tmp) / "run", console=False) as run:
...         _ = run.write_metrics({"reward": 1.5})
...     RunDir.open(pathlib.Path(tmp) / "run").is_complete
True
"""

import contextlib
import datetime as _dt
import errno
import fcntl
import fnmatch
import importlib.metadata
import json
import logging
import math
import os
import platform
import socket
import subprocess
import sys
import tempfile
import uuid
import zipfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import IO, Any

__all__ = [
    "CORRUPT_ERRORS",
    "RunDir",
    "RunDirBusy",
    "RunDirError",
    "check_archives",
    "finished_input",
    "load_checked",
    "atomic_open",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "json_ready",
]

_UMASK = os.umask(0)
os.umask(_UMASK)


class RunDirError(ValueError):
    """A run directory cannot be used as asked; ``str(err)`` is one line fit to print."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(message.split()))


class RunDirBusy(RunDirError):
    """Another live process holds the run directory's lock."""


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


def _walk(root: Path) -> tuple[list[str], list[str]]:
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


def _read_json_file(path: Path) -> Any:
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
        with os.fdopen(fd, encoding="utf-8") as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return None


def _ctime_ns(path: Path) -> int | None:
    try:
        return os.stat(path, follow_symlinks=False).st_ctime_ns
    except OSError:
        return None


def _owned(root: Path, files: list[str]) -> set[str] | None:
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
    meta = _read_json_file(root / RunDir.META)
    if not (isinstance(meta, dict) and "sporadic" in meta and "started_at" in meta):
        return None
    foreign = {str(f) for f in meta.get("foreign", []) if isinstance(f, str)}
    done = _read_json_file(root / RunDir.COMPLETE)
    listed = done.get("files") if isinstance(done, dict) else None
    fixed = {RunDir.COMPLETE, RunDir.META, "report.html"}
    if isinstance(listed, list):
        owned = set(map(str, listed)) & set(files)
    else:
        try:
            fd = os.open(root / RunDir.LOCK, os.O_RDONLY | os.O_NOFOLLOW)
            with os.fdopen(fd, "rb") as fh:
                journal = set(fh.read().decode("utf-8", "surrogateescape").splitlines())
        except OSError:
            journal = set()
        alive = max((t for t in (_ctime_ns(root / n) for n in (RunDir.LOCK, RunDir.LOG,
                                                                 RunDir.META)) if t), default=0)

        def ours(rel: str) -> bool:
            t = _ctime_ns(root / rel)
            return rel in journal or (t is not None and t <= alive)

        nested = sorted({str(Path(f).parent) for f in files
                         if Path(f).name == RunDir.META and "/" in f})
        nested = [d for d in nested if not any(d.startswith(o + "/") for o in nested)]
        inside = {f for d in nested for f in files if f.startswith(d + "/")}
        owned = {f for f in files if f not in inside and ours(f)}
        for d in nested:
            if d not in journal and not ours(f"{d}/{RunDir.META}"):
                continue
            sub = _owned(root / d, [f[len(d) + 1:] for f in files if f.startswith(d + "/")])
            owned |= {f"{d}/{f}" for f in sub or ()}
    return (owned - foreign) | (fixed & set(files))


def _is_ours_hidden(relpath: str) -> bool:
    """The lock, and the temporary files of atomic writes (``.NAME.xxxx.tmpSUFFIX``)."""
    name = Path(relpath).name
    return name == RunDir.LOCK or (name.startswith(".") and ".tmp" in name)


def _fsync_dir(path: Path) -> None:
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
    path = Path(path)
    fd, tmp = _temp_in(path)
    try:
        if mode == "wb":
            fh: IO[Any] = os.fdopen(fd, "wb")
        else:
            fh = os.fdopen(fd, "w", encoding=encoding, newline="")
        with fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise
    _fsync_dir(path.parent)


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
    _fsync_dir(path.parent)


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


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


class RunDir:
    """The directory of one run (layout in the module docstring).

    Constructing a ``RunDir`` starts (or restarts) a run: the directories are created and
    any ``COMPLETE`` marker from an earlier attempt is removed, since the directory is
    about to change. Use :meth:`open` to read a finished run without touching it.

    Used as a context manager, a clean exit marks the run complete and closes the log;
    an exception leaves it incomplete.

    Parameters
    ----------
    path : path
        The run directory (created with its parents if needed).
    console : bool
        Whether the logger also prints to the console (stderr, through rich).
    level : int
        Logging level of the run's logger.

    Attributes
    ----------
    path : Path
        Absolute path of the run directory; paths the methods return are absolute, paths
        they take may be absolute (inside the run) or relative to it.
    figures_dir, video_dir, models_dir : Path
    """

    CONFIG_TOML = "config.toml"
    CONFIG_JSON = "config.json"
    METRICS = "metrics.json"
    META = "meta.json"
    LOG = "run.log"
    COMPLETE = "COMPLETE"
    LOCK = ".lock"
    FIGURES = "figures"
    VIDEO = "video"
    MODELS = "models"

    def __init__(
        self,
        path: str | Path,
        *,
        console: bool = True,
        level: int = logging.INFO,
        force: bool = False,
        resume: bool = False,
    ):
        self.path = Path(path).absolute()
        self._readonly = False
        self._console = console
        self._level = level
        self._logger: logging.Logger | None = None
        self._lock_fh: IO[Any] | None = None
        self._claimed: set[str] = set()
        if self.path.is_symlink():
            self.path = self.path.resolve()
        if self.path.exists() and not self.path.is_dir():
            raise RunDirError(f"run directory {str(self.path)!r} exists and is not a directory")
        created = not self.path.exists()
        self.path.mkdir(parents=True, exist_ok=True)
        had_lock = (self.path / self.LOCK).exists()
        self._lock()
        try:
            self._foreign = self._take_over(force=force, resume=resume)
            self._start_journal()
        except RunDirError:
            # refused: leave the directory as it was found
            if not had_lock:
                with contextlib.suppress(OSError):
                    (self.path / self.LOCK).unlink()
            self.release()
            if created:
                with contextlib.suppress(OSError):
                    self.path.rmdir()
            raise
        try:
            for sub in (self.FIGURES, self.VIDEO, self.MODELS):
                (self.path / sub).mkdir(exist_ok=True)
            self.run_id = uuid.uuid4().hex
            meta = {
                "run_id": self.run_id,
                "started_at": _now(),
                "host": socket.gethostname(),
                "pid": os.getpid(),
                "argv": list(sys.argv),
                "python": platform.python_version(),
                "sporadic": _version(),
                "commit": _commit(),
                "packages": _package_versions(),
                # recognize(kernel="auto") reads it; numba (in "packages") decides otherwise
                "SPORADIC_KERNEL": os.environ.get("SPORADIC_KERNEL"),
                # files that were there before this run and are not its own (--force)
                "foreign": sorted(self._foreign),
            }
            self.write_json(self.META, meta)
        except BaseException:
            self.release()
            raise

    # ------------------------------------------------------------------ ownership

    KEEP = ("imitator-*",)
    """Folder names (glob) a rerun keeps: caches keyed by their content, checked on load."""
    CHECKPOINTS = ("checkpoint*",)
    """File names (glob) a rerun keeps: checkpoints, used only when they match the config."""

    def _lock(self) -> None:
        lock = self.path / self.LOCK
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
        except OSError as err:
            if err.errno == errno.ELOOP:
                raise RunDirError(
                    f"run directory {str(self.path)!r}: {self.LOCK} is a symbolic link; a run "
                    "directory may not hold links (remove it)"
                ) from None
            raise
        fh = os.fdopen(fd, "r+")
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.close()
            raise RunDirBusy(
                f"run directory {str(self.path)!r} is in use by another run"
                f"{self._owner()}; wait for it to end or choose another --out"
            ) from None
        try:
            same = os.stat(lock, follow_symlinks=False).st_ino == os.fstat(fh.fileno()).st_ino
        except FileNotFoundError:
            same = False
        if not same:  # a refused run removed the file we locked: lock the new one
            fh.close()
            return self._lock()
        self._lock_fh = fh

    def _start_journal(self) -> None:
        # the earlier run's journal was read by _take_over; this run's starts empty
        assert self._lock_fh is not None
        os.ftruncate(self._lock_fh.fileno(), 0)
        os.lseek(self._lock_fh.fileno(), 0, os.SEEK_SET)

    def claim(self, relpath: str | Path) -> Path:
        """Record that this run writes ``relpath`` (a file, or a nested run's folder).

        The writing methods and ``figure_path``/``video_path``/``model_path`` claim their
        paths themselves; call it before writing a file of the run by other means (or
        a folder another run directory will be made in), so that a rerun after a kill
        knows the file for this run's and not the user's. Returns the checked path.
        """
        target = self._child(relpath)
        rel = str(target.relative_to(self.path))
        if self._lock_fh is not None and not self._readonly and rel not in self._claimed:
            self._claimed.add(rel)
            os.write(self._lock_fh.fileno(), (rel + "\n").encode("utf-8", "surrogateescape"))
        return target

    def _heartbeat(self) -> None:
        # the lock's ctime is the run's last sign of life (see _owned)
        if self._lock_fh is not None:
            with contextlib.suppress(OSError):
                os.utime(self._lock_fh.fileno())

    def _owner(self) -> str:
        try:
            meta = json.loads((self.path / self.META).read_text(encoding="utf-8"))
            return f" (pid {meta['pid']} on {meta['host']}, started {meta['started_at']})"
        except (OSError, ValueError, KeyError, TypeError):
            return ""

    def release(self) -> None:
        """Give up the directory's lock (done on exit; the OS does it if the process dies)."""
        if self._lock_fh is not None:
            self._lock_fh.close()
            self._lock_fh = None

    def __del__(self) -> None:
        # a RunDir dropped without a with-block gives its lock back with it
        if getattr(self, "_lock_fh", None) is not None:
            self.release()

    def _kept(self, relpath: str) -> bool:
        parts = Path(relpath).parts
        return any(fnmatch.fnmatch(part, pat) for part in parts[:-1] for pat in self.KEEP) or any(
            fnmatch.fnmatch(parts[-1], pat) for pat in self.CHECKPOINTS)

    def _take_over(self, *, force: bool, resume: bool) -> set[str]:
        """Check what the directory holds, clear an earlier run's files; returns the foreign."""
        files, links = _walk(self.path)
        if links:
            target = os.readlink(self.path / links[0])
            raise RunDirError(
                f"run directory {str(self.path)!r} holds a symbolic link {links[0]} -> {target}"
                f"{f' (and {len(links) - 1} more)' if len(links) > 1 else ''}; sporadic neither "
                "reads nor writes through links in a run directory: remove it"
            )
        files = [f for f in files if not _is_ours_hidden(f)]
        earlier = _owned(self.path, files)
        owned = set() if earlier is None else earlier | {f for f in files if self._kept(f)}
        foreign = set(files) - owned
        if foreign and not force:
            shown = ", ".join(sorted(foreign)[:3]) + (", ..." if len(foreign) > 3 else "")
            what = "a run directory of sporadic that holds" if earlier else "a directory holding"
            raise RunDirError(
                f"refusing to write into {str(self.path)!r}: it is {what} {len(foreign)} "
                f"file(s) no sporadic run wrote ({shown}); choose a new or empty --out, or "
                "pass --force to write beside them (they are kept; files of the same name are "
                "replaced)"
            )
        if not resume:
            for rel in sorted(owned):
                if not self._kept(rel):
                    (self.path / rel).unlink()
        else:
            with contextlib.suppress(FileNotFoundError):
                (self.path / self.COMPLETE).unlink()
        for f in files:
            if _is_ours_hidden(f):
                with contextlib.suppress(FileNotFoundError):
                    (self.path / f).unlink()
        self._prune_empty_dirs()
        _fsync_dir(self.path)
        return foreign

    def _prune_empty_dirs(self) -> None:
        for folder, dirs, names in os.walk(self.path, topdown=False):
            if Path(folder) != self.path and not dirs and not names:
                with contextlib.suppress(OSError):
                    Path(folder).rmdir()

    @classmethod
    def open(cls, path: str | Path) -> "RunDir":
        """An existing run directory, read-only: nothing is created or removed."""
        path = Path(path)
        if not path.is_dir():
            raise FileNotFoundError(f"run directory {str(path)!r} does not exist")
        self = cls.__new__(cls)
        self.path = path.absolute()
        self._readonly = True
        self._console = False
        self._level = logging.INFO
        self._logger = None
        self._lock_fh = None
        self._claimed = set()
        self._foreign = set()
        return self

    def __repr__(self) -> str:
        return f"RunDir({str(self.path)!r})"

    def __enter__(self) -> "RunDir":
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        try:
            if exc_type is None:
                self.mark_complete()
            elif self._logger is not None:
                self._logger.error("run interrupted by %s: %s", exc_type.__name__, exc)
        finally:
            self.close()
            self._heartbeat()
            self.release()

    # ------------------------------------------------------------------ paths

    @property
    def figures_dir(self) -> Path:
        """Figures folder."""
        return self.path / self.FIGURES

    @property
    def video_dir(self) -> Path:
        """Videos folder."""
        return self.path / self.VIDEO

    @property
    def models_dir(self) -> Path:
        """Models folder."""
        return self.path / self.MODELS

    @property
    def log_path(self) -> Path:
        """The run's log file."""
        return self.path / self.LOG

    @property
    def metrics_path(self) -> Path:
        """``metrics.json``."""
        return self.path / self.METRICS

    @property
    def config_path(self) -> Path:
        """``config.toml``."""
        return self.path / self.CONFIG_TOML

    def _child(self, relpath: str | Path) -> Path:
        """``relpath`` inside the run: no '..', no link on the way, nothing outside."""
        rel = Path(relpath)
        if rel.is_absolute() and rel.is_relative_to(self.path):
            rel = rel.relative_to(self.path)
        if rel.is_absolute() or ".." in rel.parts or not rel.parts:
            raise ValueError(
                f"path must be relative to the run directory without '..', got {str(relpath)!r}"
            )
        node = self.path
        for part in rel.parts:
            node = node / part
            if node.is_symlink():
                raise RunDirError(
                    f"{str(node)!r} is a symbolic link (to {os.readlink(node)}); sporadic "
                    "neither reads nor writes through links in a run directory"
                )
        if not node.resolve().is_relative_to(self.path.resolve()):
            raise RunDirError(f"{str(node)!r} resolves outside the run directory {self.path}")
        return node

    def child(self, relpath: str | Path) -> Path:
        """The checked path of ``relpath`` inside the run (see the module docstring).

        Raises
        ------
        RunDirError
            If a symbolic link is on the way or the path resolves outside the run.
        """
        return self._child(relpath)

    def links(self) -> list[str]:
        """Relative paths of the symbolic links in the run (which nothing reads or writes)."""
        return _walk(self.path)[1]

    def read_text(self, relpath: str | Path) -> str:
        """The UTF-8 text of file ``relpath`` of the run (never through a link)."""
        fd = os.open(self._child(relpath), os.O_RDONLY | os.O_NOFOLLOW)
        with os.fdopen(fd, encoding="utf-8") as fh:
            return fh.read()

    def files(self, relpath: str | Path = ".") -> list[Path]:
        """The regular files (not links, not hidden) directly in folder ``relpath``."""
        folder = self.path if str(relpath) in ("", ".") else self._child(relpath)
        if not folder.is_dir():
            return []
        return sorted(p for p in folder.iterdir()
                      if not p.is_symlink() and p.is_file() and not p.name.startswith("."))

    @staticmethod
    def _name(name: str, default_suffix: str, what: str) -> str:
        if (
            not isinstance(name, str)
            or not name
            or "/" in name
            or "\\" in name
            or name in (".", "..")
        ):
            raise ValueError(f"{what} name must be a plain file name such as 'fig5', got {name!r}")
        return name if Path(name).suffix else name + default_suffix

    def figure_path(self, name: str) -> Path:
        """Path of figure ``name`` in ``figures/`` (``.png`` added when there is no suffix).

        Write it with :meth:`save_figure`, or through ``atomic_path(run.figure_path(n))``.
        """
        return self.claim(Path(self.FIGURES) / self._name(name, ".png", "figure"))

    def video_path(self, name: str) -> Path:
        """Path of video ``name`` in ``video/`` (``.mp4`` added when there is no suffix)."""
        return self.claim(Path(self.VIDEO) / self._name(name, ".mp4", "video"))

    def model_path(self, name: str) -> Path:
        """Path of model file ``name`` in ``models/`` (no suffix added)."""
        return self.claim(Path(self.MODELS) / self._name(name, "", "model"))

    # ------------------------------------------------------------------ writing

    def _writable(self) -> None:
        if self._readonly:
            raise PermissionError(
                f"{self!r} was opened read-only with RunDir.open; construct RunDir(path) to write"
            )

    def _target(self, relpath: str | Path) -> Path:
        """The checked, claimed path of a file to write (its parents created)."""
        self._writable()
        target = self.claim(relpath)
        target.parent.mkdir(parents=True, exist_ok=True)
        return target

    def write_bytes(self, relpath: str | Path, data: bytes) -> Path:
        """Atomically write ``data`` to ``relpath`` inside the run (parents created)."""
        return atomic_write_bytes(self._target(relpath), data)

    def write_text(self, relpath: str | Path, text: str) -> Path:
        """Atomically write ``text`` (UTF-8) to ``relpath`` inside the run."""
        return atomic_write_text(self._target(relpath), text)

    def write_json(self, relpath: str | Path, obj: Any) -> Path:
        """Atomically write ``obj`` as JSON to ``relpath`` inside the run."""
        return atomic_write_json(self._target(relpath), obj)

    def read_json(self, relpath: str | Path) -> Any:
        """Parse JSON file ``relpath`` of the run.

        Raises
        ------
        RunDirError
            One line naming the file if it is not valid JSON (truncated, corrupt).
        """
        text = self.read_text(relpath)
        try:
            return json.loads(text)
        except ValueError as err:
            raise RunDirError(
                f"{str(self._child(relpath))!r} is not valid JSON (truncated or corrupt: {err})"
            ) from None

    @contextlib.contextmanager
    def atomic_path(self, relpath: str | Path) -> Iterator[Path]:
        """:func:`atomic_path` for a file inside the run (parents created)."""
        with atomic_path(self._target(relpath)) as tmp:
            yield tmp

    def save_config(self, config: Any) -> Path:
        """Save the full resolved config as ``config.toml`` and ``config.json``."""
        from sporadic.experiments.config import to_dict, to_toml

        cls = type(config)
        header = (
            f"# {cls.__module__}.{cls.__qualname__}, saved {_now()}\n"
            "# Load with resolve_config(cls, toml_path=...); config.json is the exact copy.\n"
        )
        self.write_text(self.CONFIG_TOML, header + to_toml(config))
        self.write_json(self.CONFIG_JSON, to_dict(config))
        return self.config_path

    def load_config(self, cls: type) -> Any:
        """The config saved by :meth:`save_config`, rebuilt as an instance of ``cls``."""
        from sporadic.experiments.config import from_dict

        path = self.path / self.CONFIG_JSON
        return from_dict(cls, self.read_json(self.CONFIG_JSON), source=str(path))

    def write_metrics(self, metrics: Mapping[str, Any]) -> Path:
        """Atomically write ``metrics.json``, replacing what was there."""
        if not isinstance(metrics, Mapping):
            raise TypeError(
                f"metrics must be a mapping of names to values, got {type(metrics).__name__}"
            )
        return self.write_json(self.METRICS, dict(metrics))

    def update_metrics(self, **metrics: Any) -> Path:
        """Merge ``metrics`` into ``metrics.json`` (atomically)."""
        current = self.metrics() if self.metrics_path.exists() else {}
        current.update(metrics)
        return self.write_metrics(current)

    def metrics(self) -> dict[str, Any]:
        """The contents of ``metrics.json`` ({} when there is none yet)."""
        if not self.metrics_path.exists():
            return {}
        return dict(self.read_json(self.METRICS))

    def save_figure(
        self, fig: Any, name: str, *, caption: str | None = None, **savefig_kw: Any
    ) -> Path:
        """Save a matplotlib figure atomically as ``figures/NAME.png`` (plus caption sidecar).

        Parameters
        ----------
        fig : matplotlib.figure.Figure
            Anything with a ``savefig(path, **kw)`` method.
        name : str
            File name; ``.png`` is added when it has no suffix.
        caption : str, optional
            Shown under the figure in the HTML report (stored as ``figures/NAME.txt``).
        **savefig_kw
            Passed to ``savefig`` (``dpi=150``, ``bbox_inches="tight"``...).
        """
        target = self.figure_path(name)
        with self.atomic_path(target) as tmp:
            fig.savefig(tmp, **savefig_kw)
        if caption is not None:
            self.set_caption(target, caption)
        return target

    def set_caption(self, media_path: str | Path, caption: str) -> Path:
        """Store the report caption of a figure or video (sidecar ``NAME.txt``)."""
        return self.write_text(self._child(media_path).with_suffix(".txt"), caption)

    # ------------------------------------------------------------------ logging

    @property
    def logger(self) -> logging.Logger:
        """Logger writing to ``run.log`` and (if ``console``) to the console through rich."""
        if self._logger is None:
            self._writable()
            logger = logging.getLogger(f"sporadic.run.{uuid.uuid4().hex[:12]}")
            logger.setLevel(self._level)
            logger.propagate = False
            fh = logging.FileHandler(self.log_path, encoding="utf-8")
            fh.setFormatter(logging.Formatter("%(asctime)s %(levelname)-7s %(message)s"))
            logger.addHandler(fh)
            if self._console:
                from rich.console import Console
                from rich.logging import RichHandler

                logger.addHandler(
                    RichHandler(console=Console(stderr=True), show_path=False, markup=False)
                )
            self._logger = logger
        return self._logger

    def close(self) -> None:
        """Close the log file (the logger is recreated if used again)."""
        if self._logger is not None:
            for handler in list(self._logger.handlers):
                handler.close()
                self._logger.removeHandler(handler)
            logging.Logger.manager.loggerDict.pop(self._logger.name, None)
            self._logger = None

    # ------------------------------------------------------------------ completion

    def mark_complete(self) -> Path:
        """Write the ``COMPLETE`` marker; call it last, after every other file is written."""
        self._writable()
        if self._lock_fh is None:
            raise RunDirError(
                f"{self!r} no longer holds its lock; only the run that wrote a directory marks "
                "it complete"
            )
        meta = self.read_json(self.META)
        if not isinstance(meta, dict) or meta.get("run_id") != self.run_id:
            raise RunDirError(
                f"{self.path / self.META} was written by another run; not marking "
                f"{str(self.path)!r} complete"
            )
        files = [f for f in _walk(self.path)[0]
                 if f != self.COMPLETE and not f.startswith(".") and "/." not in f
                 and f not in self._foreign]
        if self._logger is not None:
            self._logger.info("run complete: %s", self.path)
            for handler in self._logger.handlers:
                handler.flush()
        return self.write_json(self.COMPLETE, {"completed_at": _now(), "files": files})

    @property
    def is_run_dir(self) -> bool:
        """Whether a sporadic run wrote here: its ``meta.json`` is a plain file of a run."""
        try:
            meta = self.read_json(self.META)
        except (OSError, RunDirError):
            return False
        return isinstance(meta, dict) and "sporadic" in meta and "started_at" in meta

    @property
    def is_complete(self) -> bool:
        """Whether the run finished: its ``COMPLETE`` marker exists and is valid JSON."""
        marker = self.path / self.COMPLETE
        try:
            with marker.open(encoding="utf-8") as fh:
                json.load(fh)
        except (OSError, ValueError):
            return False
        return True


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
