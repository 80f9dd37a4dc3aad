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

Every file is written atomically (:mod:`~sporadic.experiments.atomic`): a reader sees the
old file or the new one, never half of one, even if the writer is killed. The lock, the
journal and what a rerun may take over are in :mod:`~sporadic.experiments._ownership`; the
checks of another run's output a stage reads, in :mod:`~sporadic.experiments.integrity`.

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
import json
import logging
import os
import uuid
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from sporadic.experiments import _ownership, atomic, integrity
from sporadic.experiments._ownership import RunDirBusy, RunDirError, RunLock, take_over, walk
from sporadic.experiments._provenance import now, run_meta

# the writers and the input checks were split out of this module; still importable from it
from sporadic.experiments.atomic import *  # noqa: E402, F403
from sporadic.experiments.integrity import *  # noqa: E402, F403

__all__ = ["RunDir", "RunDirBusy", "RunDirError"]
__all__ += atomic.__all__ + integrity.__all__


class _In:
    """A path of the run directory, as a read-only attribute: ``run.path / name``."""

    def __init__(self, attr: str, doc: str) -> None:
        self.attr = attr
        self.__doc__ = doc

    def __get__(self, run: Any, owner: type) -> Any:
        return self if run is None else run.path / getattr(run, self.attr)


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
    META = _ownership.META
    LOG = _ownership.LOG
    COMPLETE = _ownership.COMPLETE
    LOCK = _ownership.LOCK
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
        self._lock: RunLock | None = None
        self._claimed: set[str] = set()
        if self.path.is_symlink():
            self.path = self.path.resolve()
        if self.path.exists() and not self.path.is_dir():
            raise RunDirError(f"run directory {str(self.path)!r} exists and is not a directory")
        created = not self.path.exists()
        self.path.mkdir(parents=True, exist_ok=True)
        had_lock = (self.path / self.LOCK).exists()
        self._lock = RunLock(self.path)
        try:
            self._foreign = take_over(self.path, force=force, resume=resume, keep=self.KEEP,
                                      checkpoints=self.CHECKPOINTS)
            self._lock.restart_journal()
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
            self.write_json(self.META, run_meta(self.run_id, self._foreign))
        except BaseException:
            self.release()
            raise

    # ------------------------------------------------------------------ ownership

    KEEP = ("imitator-*",)
    """Folder names (glob) a rerun keeps: caches keyed by their content, checked on load."""
    CHECKPOINTS = ("checkpoint*",)
    """File names (glob) a rerun keeps: checkpoints, used only when they match the config."""

    def claim(self, relpath: str | Path) -> Path:
        """Record that this run writes ``relpath`` (a file, or a nested run's folder).

        The writing methods and ``figure_path``/``video_path``/``model_path`` claim their
        paths themselves; call it before writing a file of the run by other means (or
        a folder another run directory will be made in), so that a rerun after a kill
        knows the file for this run's and not the user's. Returns the checked path.
        """
        target = self._child(relpath)
        rel = str(target.relative_to(self.path))
        if self._lock is not None and not self._readonly and rel not in self._claimed:
            self._claimed.add(rel)
            self._lock.record(rel)
        return target

    def release(self) -> None:
        """Give up the directory's lock (done on exit; the OS does it if the process dies)."""
        if self._lock is not None:
            self._lock.release()
            self._lock = None

    def __del__(self) -> None:
        # a RunDir dropped without a with-block gives its lock back with it
        if getattr(self, "_lock", None) is not None:
            self.release()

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
        self._lock = None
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
            if self._lock is not None:
                self._lock.heartbeat()
            self.release()

    # ------------------------------------------------------------------ paths

    figures_dir = _In("FIGURES", "Figures folder.")
    video_dir = _In("VIDEO", "Videos folder.")
    models_dir = _In("MODELS", "Models folder.")
    log_path = _In("LOG", "The run's log file.")
    metrics_path = _In("METRICS", "``metrics.json``.")
    config_path = _In("CONFIG_TOML", "``config.toml``.")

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
        return walk(self.path)[1]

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
        return atomic.atomic_write_bytes(self._target(relpath), data)

    def write_text(self, relpath: str | Path, text: str) -> Path:
        """Atomically write ``text`` (UTF-8) to ``relpath`` inside the run."""
        return atomic.atomic_write_text(self._target(relpath), text)

    def write_json(self, relpath: str | Path, obj: Any) -> Path:
        """Atomically write ``obj`` as JSON to ``relpath`` inside the run."""
        return atomic.atomic_write_json(self._target(relpath), obj)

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
        with atomic.atomic_path(self._target(relpath)) as tmp:
            yield tmp

    def save_config(self, config: Any) -> Path:
        """Save the full resolved config as ``config.toml`` and ``config.json``."""
        from sporadic.experiments.config import to_dict, to_toml

        cls = type(config)
        header = (
            f"# {cls.__module__}.{cls.__qualname__}, saved {now()}\n"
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
        if self._lock is None:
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
        files = [f for f in walk(self.path)[0]
                 if f != self.COMPLETE and not f.startswith(".") and "/." not in f
                 and f not in self._foreign]
        if self._logger is not None:
            self._logger.info("run complete: %s", self.path)
            for handler in self._logger.handlers:
                handler.flush()
        return self.write_json(self.COMPLETE, {"completed_at": now(), "files": files})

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
