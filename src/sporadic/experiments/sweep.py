"""Sweeps: seeds x conditions as independent trials, resumable, on a process pool or Ray.

A sweep is a list of :class:`Trial` (a condition name, a seed, JSON parameters) and a
trial function ``fn(trial) -> dict of metrics``. ``fn`` must be an importable top-level
function (or a picklable callable object) so that worker processes can load it.

:func:`run_sweep` writes each finished trial's record atomically to
``OUT/trials/<trial_id>.json`` the moment it finishes. A sweep that is killed and
restarted with the same trials skips those already written and runs only the rest, so
no finished trial is lost and none runs twice. At the end the records are collected into
``OUT/results.csv`` (one row per trial) and ``OUT/summary.csv`` / ``OUT/summary.json``
(per condition and metric: n, mean, standard deviation and a t-based 95 % confidence
interval of the mean).

Backends (``BACKENDS``):

``"local"``
    A ``concurrent.futures`` process pool with the ``"spawn"`` start method, so that each
    worker starts clean (safe with MuJoCo and OpenGL contexts, which do not survive
    ``fork``). Workers run with one BLAS/OpenMP thread each (``THREAD_ENV_VARS``) unless
    the caller's environment sets those variables.
``"ray"``
    Ray tasks (``pip install 'sporadic[ray]'``): on an existing cluster given by
    ``address``, or on a local ``ray.init(num_cpus=n_workers)``.
``"serial"``
    In the calling process, one trial after another (for debugging with ``pdb``).

The trial function alone decides the result from the trial, so the same trials give the
same metrics on every backend.

Interruptions. Local workers ignore SIGINT: on Ctrl-C the driver records what has finished
(every finished trial's record is already on disk), terminates its workers and re-raises
``KeyboardInterrupt`` within a few seconds. A worker watches its parent and exits when the
driver is gone (killed with SIGKILL, say), so no orphan keeps computing; the trial it was
running has no record, and the resumed sweep runs it (once).

Examples
--------
>>> trials = make_trials(["a", "b"], seeds=2)
>>> [(t.condition, t.seed) for t in trials]
[('a', 0), ('a', 1), ('b', 0), ('b', 1)]
>>> trials[0].id
'a-s0-f65cf7c0b9'
"""

import concurrent.futures as cf
import contextlib
import csv
import hashlib
import io
import json
import logging
import math
import multiprocessing
import os
import pickle
import re
import signal
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sporadic.experiments.rundir import atomic_write_json, atomic_write_text, json_ready

__all__ = [
    "BACKENDS",
    "SweepError",
    "SweepResult",
    "Trial",
    "load_records",
    "make_trials",
    "run_sweep",
    "summarize",
]

BACKENDS = ("local", "ray", "serial")
"""Names accepted by ``run_sweep(backend=...)``."""

TRIALS_DIR = "trials"
RESULTS_CSV = "results.csv"
SUMMARY_CSV = "summary.csv"
SUMMARY_JSON = "summary.json"

RESERVED_COLUMNS = frozenset({"trial_id", "condition", "seed", "elapsed_s"})
"""Columns of the results table that a trial's metrics may not use as names."""

THREAD_ENV_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
"""Set to 1 in local workers unless already set, so n workers use n cores, not n^2."""

_SLUG_RE = re.compile(r"[^A-Za-z0-9_.]+")
_log = logging.getLogger("sporadic.sweep")


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


@dataclass(frozen=True)
class Trial:
    """One independent run of a sweep.

    Parameters
    ----------
    condition : str
        Name of the condition (the experimental arm), e.g. ``"guided"``.
    seed : int
        Seed of the trial's random generator, >= 0.
    params : dict
        JSON-serialisable parameters given to the trial function (e.g. the full config).

    The :attr:`id` is a stable function of all three: ``<condition>-s<seed>-<hash>``.
    """

    condition: str
    seed: int
    params: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.condition, str) or not self.condition.strip():
            raise ValueError(f"Trial condition must be a non-empty string, got {self.condition!r}")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise ValueError(f"Trial seed must be an int >= 0, got {self.seed!r}")
        if not isinstance(self.params, Mapping):
            raise TypeError(f"Trial params must be a dict, got {type(self.params).__name__}")
        try:
            plain = json.loads(_canonical(json_ready(dict(self.params))))
        except (TypeError, ValueError) as err:
            raise TypeError(f"Trial params must be JSON-serialisable: {err}") from None
        object.__setattr__(self, "params", plain)

    def __hash__(self) -> int:
        return hash(self.id)

    @property
    def id(self) -> str:
        """Stable identifier, safe as a file name: ``<condition>-s<seed>-<10 hex digits>``."""
        digest = hashlib.sha256(_canonical(self.to_dict()).encode()).hexdigest()[:10]
        slug = _SLUG_RE.sub("_", self.condition).strip("_") or "c"
        return f"{slug}-s{self.seed}-{digest}"

    def to_dict(self) -> dict[str, Any]:
        """``{"condition", "seed", "params"}``."""
        return {"condition": self.condition, "seed": self.seed, "params": dict(self.params)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Trial":
        """Inverse of :meth:`to_dict`."""
        return cls(data["condition"], data["seed"], data.get("params", {}))


def make_trials(
    conditions: Sequence[str] | Mapping[str, Mapping[str, Any]],
    seeds: int | Iterable[int],
    params: Mapping[str, Any] | None = None,
) -> list[Trial]:
    """Every (condition, seed) pair as a :class:`Trial`, condition-major.

    Parameters
    ----------
    conditions : sequence of str, or mapping of str to dict
        Condition names, or names mapped to the parameters of that condition (merged over
        ``params``).
    seeds : int or iterable of int
        ``n`` means seeds ``0 .. n-1``.
    params : dict, optional
        Parameters shared by every trial.
    """
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        if seeds < 1:
            raise ValueError(f"seeds must be >= 1 when given as a count, got {seeds}")
        seed_list = list(range(seeds))
    else:
        seed_list = list(seeds)
    if not seed_list:
        raise ValueError("seeds is empty; give a count or a list of seeds")
    if isinstance(conditions, str):
        raise TypeError(f"conditions must be a list of names, got the string {conditions!r}")
    cond_params = (
        {c: dict(p) for c, p in conditions.items()}
        if isinstance(conditions, Mapping)
        else {c: {} for c in conditions}
    )
    if not cond_params:
        raise ValueError("conditions is empty; give at least one condition name")
    base = dict(params or {})
    return [Trial(c, s, {**base, **p}) for c, p in cond_params.items() for s in seed_list]


class SweepError(RuntimeError):
    """Some trials of a sweep failed; the others' results are saved.

    Attributes
    ----------
    failures : dict
        Trial id -> formatted traceback (or reason) of each failed trial.
    """

    def __init__(self, failures: Mapping[str, str], n_total: int):
        self.failures = dict(failures)
        first_id, first_tb = next(iter(self.failures.items()))
        last_line = first_tb.strip().splitlines()[-1] if first_tb.strip() else "?"
        super().__init__(
            f"{len(self.failures)} of {n_total} trials failed (first: {first_id}: {last_line}); "
            "finished trials are saved, fix the cause and rerun to do only the rest"
        )


def _execute(fn: Callable[[Trial], Mapping[str, Any]], trial: Trial) -> tuple[str, Any, float]:
    """Run one trial in a worker; never raises (the traceback travels back as text)."""
    start = time.perf_counter()
    try:
        metrics = fn(trial)
        if not isinstance(metrics, Mapping):
            raise TypeError(
                f"the trial function must return a dict of metrics, got {type(metrics).__name__}"
            )
        clash = sorted(RESERVED_COLUMNS.intersection(metrics))
        if clash:
            raise ValueError(
                f"metric names {clash} are reserved for the results table; rename them"
            )
        plain = json_ready(dict(metrics))
        _canonical(plain)
    except BaseException as err:  # noqa: BLE001 - reported to the driver
        if isinstance(err, KeyboardInterrupt):
            raise
        return "error", traceback.format_exc(), time.perf_counter() - start
    return "ok", plain, time.perf_counter() - start


PARENT_POLL_S = 0.25
"""How often a local worker checks that the driver is still alive (s)."""


def _worker_init(parent_pid: int) -> None:
    """Initializer of local workers: leave Ctrl-C to the driver, die with the driver."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(PARENT_POLL_S)
        os._exit(1)  # the driver is gone: nobody will read this trial's result

    threading.Thread(target=watch, name="sporadic-parent-watch", daemon=True).start()


def _end_workers(timeout: float = 3.0) -> None:
    """Terminate this process's multiprocessing children (the pool's workers), then kill."""
    children = multiprocessing.active_children()
    for p in children:
        p.terminate()
    deadline = time.monotonic() + timeout
    for p in children:
        p.join(max(0.0, deadline - time.monotonic()))
        if p.is_alive():
            p.kill()
            p.join(1.0)


def _record_path(out_dir: Path, trial: Trial) -> Path:
    return out_dir / TRIALS_DIR / f"{trial.id}.json"


def _load_done(out_dir: Path, trial: Trial) -> dict[str, Any] | None:
    path = _record_path(out_dir, trial)
    try:
        with path.open(encoding="utf-8") as fh:
            record = json.load(fh)
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as err:
        _log.warning("re-running %s: its record %s is unreadable (%s)", trial.id, path, err)
        return None
    if not isinstance(record, dict) or record.get("trial") != {"id": trial.id, **trial.to_dict()}:
        _log.warning("re-running %s: its record %s belongs to another trial", trial.id, path)
        return None
    return record


def _check_picklable(fn: Any) -> None:
    try:
        pickle.dumps(fn)
    except Exception as err:  # noqa: BLE001 - any pickling failure means the same thing
        name = getattr(fn, "__qualname__", repr(fn))
        raise TypeError(
            f"fn must be picklable for worker processes (an importable top-level function), "
            f"got {name}: {err}"
        ) from None


def run_sweep(
    fn: Callable[[Trial], Mapping[str, Any]],
    trials: Iterable[Trial],
    out_dir: str | Path,
    *,
    backend: str = "local",
    n_workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
    logger: logging.Logger | None = None,
    claim: Callable[[Path], Any] | None = None,
) -> "SweepResult":
    """Run every trial not yet finished in ``out_dir``, then tabulate all of them.

    Parameters
    ----------
    fn : callable
        ``fn(trial) -> dict`` of metrics (JSON-serialisable; numbers are summarised).
        Must be picklable: an importable top-level function or callable object.
    trials : iterable of Trial
        Distinct trials (by id).
    out_dir : path
        Sweep directory; records go to ``out_dir/trials/<trial_id>.json``.
    backend : {"local", "ray", "serial"}
        See the module docstring.
    n_workers : int, optional
        Worker processes (local) or concurrent tasks / local CPUs (ray). Default: the
        number of CPUs, at most the number of trials to run.
    address : str, optional
        Ray cluster address (``"auto"``, ``"ray://host:10001"``); ray backend only. Without
        it a local Ray is started with ``num_cpus=n_workers`` (an already running
        ``ray.init`` in this process is reused).
    progress : bool
        Show a rich progress bar on stderr.
    logger : logging.Logger, optional
        Where to log (default ``logging.getLogger("sporadic.sweep")``).
    claim : callable, optional
        Called with each file's path before the sweep writes it (``RunDir.claim`` of the
        run directory ``out_dir`` is, so that a rerun after a kill knows them for its own).

    Returns
    -------
    SweepResult
        Every trial's record, in the order of ``trials``.

    Raises
    ------
    SweepError
        If some trials failed. The other trials' records are written before it is raised.
    """
    log = logger or _log
    trials = list(trials)
    if not trials:
        raise ValueError("trials is empty; make some with make_trials(conditions, seeds)")
    for t in trials:
        if not isinstance(t, Trial):
            raise TypeError(f"trials must be Trial objects, got {type(t).__name__}")
    ids = [t.id for t in trials]
    if len(set(ids)) != len(ids):
        dup = next(i for i in ids if ids.count(i) > 1)
        raise ValueError(f"trials contain the same trial twice ({dup}); trial ids must be unique")
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}; got {backend!r}")
    if not callable(fn):
        raise TypeError(f"fn must be callable, got {type(fn).__name__}")
    if n_workers is not None and (not isinstance(n_workers, int) or n_workers < 1):
        raise ValueError(f"n_workers must be an int >= 1, got {n_workers!r}")
    if address is not None and backend != "ray":
        raise ValueError(f"address is for backend='ray' only; got backend={backend!r}")
    if backend == "local":
        _check_picklable(fn)

    out = Path(out_dir)
    (out / TRIALS_DIR).mkdir(parents=True, exist_ok=True)
    records: dict[str, dict[str, Any]] = {}
    pending: list[Trial] = []
    for t in trials:
        done = _load_done(out, t)
        if done is None:
            pending.append(t)
        else:
            records[t.id] = done
    n_skipped = len(records)
    log.info(
        "sweep %s: %d trials, %d already finished, %d to run on %s",
        out,
        len(trials),
        n_skipped,
        len(pending),
        backend,
    )
    failures: dict[str, str] = {}

    own = claim or (lambda path: path)

    def finish(trial: Trial, status: str, payload: Any, elapsed: float) -> None:
        error_path = out / TRIALS_DIR / f"{trial.id}.error.txt"
        own(error_path)
        own(_record_path(out, trial))
        if status == "ok":
            record = {
                "trial": {"id": trial.id, **trial.to_dict()},
                "metrics": payload,
                "elapsed_s": round(elapsed, 6),
                "backend": backend,
                "finished_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            }
            atomic_write_json(_record_path(out, trial), record)
            if error_path.exists():
                error_path.unlink()
            records[trial.id] = record
        else:
            failures[trial.id] = str(payload)
            atomic_write_text(error_path, str(payload))
            last = str(payload).strip().splitlines()[-1:] or ["?"]
            log.error("trial %s failed: %s", trial.id, last[0])

    if pending:
        workers = n_workers or max(1, min(len(pending), os.cpu_count() or 1))
        with _progress_bar(progress, len(trials), n_skipped, backend) as advance:
            if backend == "serial":
                for t in pending:
                    finish(t, *_execute(fn, t))
                    advance()
            elif backend == "local":
                _run_local(fn, pending, workers, finish, advance)
            else:
                _run_ray(fn, pending, n_workers, address, finish, advance)

    if failures:
        raise SweepError(failures, len(trials))
    result = SweepResult(tuple(records[i] for i in ids), n_run=len(pending), n_skipped=n_skipped)
    for name in (RESULTS_CSV, SUMMARY_CSV, SUMMARY_JSON):
        own(out / name)
    result.write(out)
    return result


def _run_local(
    fn: Callable[[Trial], Mapping[str, Any]],
    pending: list[Trial],
    workers: int,
    finish: Callable[..., None],
    advance: Callable[[], None],
) -> None:
    ctx = multiprocessing.get_context("spawn")
    pool = cf.ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=_worker_init, initargs=(os.getpid(),)
    )
    try:
        # Workers are spawned inside submit() and inherit the environment at that moment.
        with _single_threaded_children():
            futures = {pool.submit(_execute, fn, t): t for t in pending}
        for fut in cf.as_completed(futures):
            trial = futures[fut]
            try:
                status, payload, elapsed = fut.result()
            except BrokenProcessPool as err:
                status, payload, elapsed = "error", f"worker process died: {err!r}", 0.0
            except Exception as err:  # noqa: BLE001 - e.g. unpicklable results
                status, payload, elapsed = "error", "".join(traceback.format_exception(err)), 0.0
            finish(trial, status, payload, elapsed)
            advance()
    except BaseException:
        # Ctrl-C (or any error): the finished trials are recorded already; end the workers
        # now rather than wait for the trials they are running
        pool.shutdown(wait=False, cancel_futures=True)
        _end_workers()
        raise
    pool.shutdown(wait=True)


@contextlib.contextmanager
def _single_threaded_children() -> Iterator[None]:
    added = [k for k in THREAD_ENV_VARS if k not in os.environ]
    for key in added:
        os.environ[key] = "1"
    try:
        yield
    finally:
        for key in added:
            os.environ.pop(key, None)


def _run_ray(
    fn: Callable[[Trial], Mapping[str, Any]],
    pending: list[Trial],
    n_workers: int | None,
    address: str | None,
    finish: Callable[..., None],
    advance: Callable[[], None],
) -> None:
    try:
        import ray
    except ImportError:
        raise ImportError(
            "backend='ray' needs Ray, which is not installed: pip install 'sporadic[ray]'"
        ) from None
    started = False
    if not ray.is_initialized():
        if address is not None:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(
                num_cpus=n_workers or os.cpu_count() or 1,
                include_dashboard=False,
                log_to_driver=False,
            )
        started = True
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(_execute)
        fn_ref = ray.put(fn)
        limit = n_workers or len(pending)
        queue = list(pending)
        in_flight: dict[Any, Trial] = {}
        while queue or in_flight:
            while queue and len(in_flight) < limit:
                t = queue.pop(0)
                in_flight[remote.remote(fn_ref, t)] = t
            ready, _ = ray.wait(list(in_flight), num_returns=1)
            for ref in ready:
                trial = in_flight.pop(ref)
                try:
                    status, payload, elapsed = ray.get(ref)
                except Exception as err:  # noqa: BLE001 - a worker died or a task failed
                    status, payload, elapsed = "error", f"ray task failed: {err!r}", 0.0
                finish(trial, status, payload, elapsed)
                advance()
    finally:
        if started:
            ray.shutdown()


class _progress_bar:
    """Context manager yielding ``advance()``; a rich bar on stderr when enabled."""

    def __init__(self, enabled: bool, total: int, done: int, backend: str):
        self.enabled, self.total, self.done, self.backend = enabled, total, done, backend
        self._progress: Any = None

    def __enter__(self) -> Callable[[], None]:
        if not self.enabled:
            return lambda: None
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self._progress = Progress(
            TextColumn(f"sweep ({self.backend})"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            console=Console(stderr=True),
        )
        self._progress.start()
        task = self._progress.add_task("trials", total=self.total, completed=self.done)
        return lambda: self._progress.advance(task)

    def __exit__(self, *exc: Any) -> None:
        if self._progress is not None:
            self._progress.stop()


# ----------------------------------------------------------------------------- tables


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float))


def summarize(rows: Sequence[Mapping[str, Any]], confidence: float = 0.95) -> list[dict[str, Any]]:
    """Per condition and numeric metric: n, mean, std and a t-based confidence interval.

    The interval is mean +- t_{(1+c)/2, n-1} * s / sqrt(n), with s the sample standard
    deviation (ddof=1) and t the Student quantile (``scipy.stats.t``). With one value, or
    a non-finite one, the spread and interval are ``None``. Booleans count as 0/1.

    Parameters
    ----------
    rows : sequence of dict
        Flat rows with a ``"condition"`` key and metric columns; ``"seed"``,
        ``"trial_id"`` and ``"elapsed_s"`` are not summarised.
    confidence : float
        Coverage of the interval, in (0, 1).

    Returns
    -------
    list of dict
        ``{"condition", "metric", "n", "mean", "std", "sem", "ci_low", "ci_high"}``,
        conditions and metrics in order of first appearance.

    Examples
    --------
    >>> rows = [{"condition": "a", "x": v} for v in (1.0, 2.0, 3.0)]
    >>> s = summarize(rows)[0]
    >>> s["mean"], s["n"], round(s["ci_low"], 4), round(s["ci_high"], 4)
    (2.0, 3, -0.4841, 4.4841)
    """
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    from scipy import stats

    skip = {"condition", "seed", "trial_id", "elapsed_s"}
    groups: dict[str, dict[str, list[float]]] = {}
    for row in rows:
        cond = str(row["condition"])
        group = groups.setdefault(cond, {})
        for key, value in row.items():
            if key in skip:
                continue
            if value is None or _is_number(value):
                group.setdefault(key, []).append(math.nan if value is None else float(value))
    out = []
    for cond, metrics in groups.items():
        for name, values in metrics.items():
            n = len(values)
            mean = math.fsum(values) / n
            std = sem = lo = hi = None
            if n >= 2 and all(math.isfinite(v) for v in values):
                std = math.sqrt(math.fsum((v - mean) ** 2 for v in values) / (n - 1))
                sem = std / math.sqrt(n)
                half = float(stats.t.ppf((1 + confidence) / 2, n - 1)) * sem
                lo, hi = mean - half, mean + half
            out.append(
                {
                    "condition": cond,
                    "metric": name,
                    "n": n,
                    "mean": mean,
                    "std": std,
                    "sem": sem,
                    "ci_low": lo,
                    "ci_high": hi,
                }
            )
    return out


def _csv_text(rows: Sequence[Mapping[str, Any]]) -> str:
    columns: list[str] = []
    for row in rows:
        for key in row:
            if key not in columns:
                columns.append(key)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow(
            {
                k: (json.dumps(v) if isinstance(v, (list, dict)) else ("" if v is None else v))
                for k, v in row.items()
            }
        )
    return buf.getvalue()


@dataclass(frozen=True)
class SweepResult:
    """The records of a sweep's trials and their tables.

    Attributes
    ----------
    records : tuple of dict
        ``{"trial": {"id", "condition", "seed", "params"}, "metrics": {...},
        "elapsed_s", "backend", "finished_at"}`` per trial, in trial order.
    n_run, n_skipped : int
        Trials run by this call, and trials found finished in the directory.
    """

    records: tuple[dict[str, Any], ...]
    n_run: int = 0
    n_skipped: int = 0

    def rows(self) -> list[dict[str, Any]]:
        """One flat row per trial: trial_id, condition, seed, the metrics, elapsed_s."""
        return [
            {
                "trial_id": r["trial"]["id"],
                "condition": r["trial"]["condition"],
                "seed": r["trial"]["seed"],
                **r["metrics"],
                "elapsed_s": r.get("elapsed_s"),
            }
            for r in self.records
        ]

    def metrics(self) -> dict[str, dict[str, Any]]:
        """Trial id -> metrics (compare these across backends; timings are left out)."""
        return {r["trial"]["id"]: r["metrics"] for r in self.records}

    def summary(self, confidence: float = 0.95) -> list[dict[str, Any]]:
        """:func:`summarize` of :meth:`rows`."""
        return summarize(self.rows(), confidence)

    def write(self, out_dir: str | Path) -> None:
        """Write results.csv, summary.csv and summary.json into ``out_dir`` (atomically)."""
        out = Path(out_dir)
        summary = self.summary()
        atomic_write_text(out / RESULTS_CSV, _csv_text(self.rows()))
        atomic_write_text(out / SUMMARY_CSV, _csv_text(summary))
        atomic_write_json(out / SUMMARY_JSON, summary)


def load_records(out_dir: str | Path) -> SweepResult:
    """Every finished trial record in ``out_dir/trials/`` (sorted by trial id)."""
    folder = Path(out_dir) / TRIALS_DIR
    if not folder.is_dir():
        raise FileNotFoundError(f"{str(folder)!r} does not exist; is {str(out_dir)!r} a sweep?")
    records = []
    for path in sorted(folder.glob("*.json")):
        if path.name.startswith("."):  # an atomic write in progress (or killed mid-way)
            continue
        with path.open(encoding="utf-8") as fh:
            records.append(json.load(fh))
    return SweepResult(tuple(records), n_run=0, n_skipped=len(records))
