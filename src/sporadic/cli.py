"""The ``sporadic`` command.

Built-in commands: ``report RUN_DIR`` (the HTML report of a run directory), ``sweep NAME``
(a registered experiment over seeds x conditions, resumable, on a local process pool or
Ray) and ``experiments`` (what is registered). Every experiment registered in
:mod:`sporadic.experiments.registry` is a command of its own, ``sporadic NAME --out DIR
[--config FILE] [--set KEY=VALUE ...]``, that runs it once into a run directory.

A bad option, argument or config value prints ONE line on stderr and exits with code 2;
no traceback. A failing experiment is a bug and shows its traceback (exit code 1).

The entry point ``sporadic = "sporadic.cli:app"`` calls :func:`main`.
"""

import contextlib
import json
import re
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Annotated, Any

import typer

from sporadic.experiments import registry
from sporadic.experiments.config import (
    ConfigError,
    describe,
    example_override,
    resolve_config,
)
from sporadic.experiments.rundir import RunDirError
from sporadic.experiments.sweep import BACKENDS, SweepError

__all__ = ["app", "main", "parse_seeds"]

# Typer >= 0.20 vendors click; find its exception classes without naming either module.
_CLICK_EXCEPTION = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "ClickException")
_USAGE_ERROR = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError")


class _App(typer.Typer):
    """Typer app whose call goes through :func:`main` (one-line errors, exit codes)."""

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        argv = kwargs.pop("args", args[0] if args else None)
        sys.exit(main(argv))


app = _App(
    name="sporadic",
    help=(
        "Robots that learn on their own and from each other by sporadic imitation. "
        "Run an experiment into a run directory, sweep it over seeds and conditions, "
        "and build the HTML report of a run."
    ),
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)

_SEEDS_HELP = (
    "Seeds: N for 0..N-1, A-B for A..B inclusive, or a list A,B,C (a single seed S: 'S,')."
)
_SET_HELP = (
    "Override one config field of NAME, e.g. --set n_traces=200 for explore (repeatable; "
    "later wins). 'sporadic experiments NAME' lists the fields."
)


def _set_opt(config_cls: type) -> Any:
    """The ``--set`` option of an experiment's command, its example a field of its config."""
    return typer.Option(
        "--set", "-s", metavar="KEY=VALUE", show_default=False,
        help=f"Override one config field, e.g. --set {example_override(config_cls)} (repeatable; "
        "later wins). List the fields with --show-config.",
    )
_CONFIG_HELP = "TOML file of config values ([section] tables); --set wins over it."

def _opt(help: str, **kw: Any) -> Any:
    """A ``typer.Option`` whose default its help states (so it is not shown again)."""
    return typer.Option(help=help, show_default=False, **kw)


ConfigOpt = Annotated[
    Path | None,
    typer.Option("--config", "-c", help=_CONFIG_HELP, dir_okay=False, show_default=False),
]
JsonOpt = Annotated[
    bool,
    typer.Option("--json", help="Print metrics.json instead of the summary (for scripts)."),
]
ForceOpt = Annotated[
    bool,
    typer.Option(
        "--force",
        help="Write into OUT even if it holds files no sporadic run wrote (they are kept).",
    ),
]
SetOpt = Annotated[
    list[str] | None,
    typer.Option("--set", "-s", help=_SET_HELP, metavar="KEY=VALUE", show_default=False),
]


MAX_SEEDS = 100_000
"""Most seeds one sweep takes (a longer list is a typo, not a sweep)."""


def parse_seeds(text: str) -> list[int]:
    """Parse a ``--seeds`` value: ``"5"`` -> 0..4, ``"2-4"`` -> 2, 3, 4, ``"1,7"`` -> 1, 7.

    Examples
    --------
    >>> parse_seeds("3"), parse_seeds("2-4"), parse_seeds("7,"), parse_seeds("1, 9")
    ([0, 1, 2], [2, 3, 4], [7], [1, 9])
    """
    t = text.strip()

    def too_many(n: int) -> typer.BadParameter:
        return typer.BadParameter(
            f"{text!r} names {n} seeds; a sweep takes at most {MAX_SEEDS}", param_hint="--seeds"
        )

    try:
        if "," in t:
            if t.count(",") > MAX_SEEDS:
                raise too_many(t.count(","))
            seeds = [int(p) for p in t.split(",") if p.strip()]
        elif m := re.fullmatch(r"(\d+)\s*[-:]\s*(\d+)", t):
            lo, hi = int(m.group(1)), int(m.group(2))
            if hi < lo:
                raise ValueError
            if hi - lo + 1 > MAX_SEEDS:
                raise too_many(hi - lo + 1)
            seeds = list(range(lo, hi + 1))
        else:
            n = int(t)
            if n < 1:
                raise ValueError
            if n > MAX_SEEDS:
                raise too_many(n)
            seeds = list(range(n))
    except ValueError:
        raise typer.BadParameter(
            f"expected N, A-B or a list A,B,C of seeds >= 0, got {text!r}", param_hint="--seeds"
        ) from None
    if not seeds or any(s < 0 for s in seeds):
        raise typer.BadParameter(f"seeds must be >= 0, got {text!r}", param_hint="--seeds")
    if len(set(seeds)) != len(seeds):
        raise typer.BadParameter(f"a seed is repeated in {text!r}", param_hint="--seeds")
    return seeds


class _Interrupted(Exception):
    """Ctrl-C inside a command, carried past Typer (which turns it into a silent exit 130)."""


@contextlib.contextmanager
def _interruptible(out: Path, sweep: bool) -> Iterator[None]:
    try:
        yield
    except KeyboardInterrupt:
        if sweep:
            done = len(list((out / "trials").glob("*.json"))) if (out / "trials").is_dir() else 0
            what = f"{done} finished trials are saved in {out}; rerun the same command to resume"
        else:
            what = f"the run in {out} is incomplete (no COMPLETE); rerun to start it again"
        raise _Interrupted(f"sporadic: interrupted; {what}") from None


def _experiment(name: str) -> registry.Experiment:
    try:
        return registry.get(name)
    except ValueError as err:
        raise typer.BadParameter(str(err), param_hint="NAME") from None


def _show_config(exp: registry.Experiment) -> None:
    typer.echo(f"{exp.name}: {exp.config_cls.__module__}.{exp.config_cls.__qualname__}")
    if exp.help:
        typer.echo(f"  {exp.help}")
    if exp.conditions:
        typer.echo("conditions (for sweeps):")
        for cond, overrides in exp.conditions.items():
            shown = ", ".join(f"{k}={v!r}" for k, v in overrides.items()) or "(config as given)"
            typer.echo(f"  {cond}: {shown}")
    typer.echo("config fields (--set KEY=VALUE):")
    for info in describe(exp.config_cls):
        default = json.dumps(info.default) if info.has_default else "(required)"
        typer.echo(f"  {info.key} = {default}  [{info.type}]")
        if info.help:
            typer.echo(f"      {info.help}")


def _report(out: Path, title: str | None, exp: registry.Experiment | None = None) -> Path:
    import warnings

    from sporadic.report.html import build_report
    from sporadic.report.terminal import KEY_METRICS

    kw: dict[str, Any] = {}
    if exp is not None:
        kw = {"what": exp.help, "key_metrics": KEY_METRICS.get(exp.name, ())}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        path = build_report(out, title=title, **kw)
    for w in caught:
        _error_line(f"sporadic: warning: {w.message}")
    return path


@app.command("report")
def report_cmd(
    run_dir: Annotated[
        Path,
        typer.Argument(
            help="Run directory (from a run or a sweep).",
            metavar="RUN_DIR",
            exists=True,
            file_okay=False,
            dir_okay=True,
            show_default=False,
        ),
    ],
    title: Annotated[
        str | None, typer.Option(help="Page title (default: 'Run <dir name>').")
    ] = None,
) -> None:
    """Build RUN_DIR/report.html: config, metrics, tables, figures and videos of the run.

    A sweep's directory gets one page for the whole sweep: each metric per condition with
    its 95 % confidence interval, the curves with bands over seeds, and each trial's own
    report (written too) linked.
    """
    typer.echo(str(_report(run_dir, title)))


@app.command("experiments")
def experiments_cmd(
    name: Annotated[
        str | None,
        typer.Argument(
            help="Show this experiment's conditions and config fields.", show_default=False
        ),
    ] = None,
) -> None:
    """List the registered experiments, or show one's conditions and config fields."""
    if name is not None:
        _show_config(_experiment(name))
        return
    exps = registry.experiments()
    if not exps:
        typer.echo("no experiments registered")
    for exp in exps:
        conds = f"  (conditions: {', '.join(exp.conditions)})" if exp.conditions else ""
        typer.echo(f"{exp.name}: {exp.help}{conds}")


@app.command("sweep")
def sweep_cmd(
    name: Annotated[
        str,
        typer.Argument(help="Registered experiment to sweep.", metavar="NAME", show_default=False),
    ],
    seeds: Annotated[str, typer.Option(help=_SEEDS_HELP)] = "5",
    conditions: Annotated[str | None, _opt(
        "Comma-separated subset of the experiment's conditions (default: all).")] = None,
    backend: Annotated[str, typer.Option(help=f"Where trials run: {' | '.join(BACKENDS)}.")
                       ] = "local",
    address: Annotated[str | None, _opt(
        "Ray cluster address (e.g. auto, ray://host:10001); default: start a local Ray.")] = None,
    workers: Annotated[int | None, _opt(
        "Worker processes / concurrent trials (default: the CPU count).", min=1)] = None,
    out: Annotated[Path | None, _opt(
        "Sweep directory (default: runs/sweep-NAME). Rerun to resume.")] = None,
    config: ConfigOpt = None,
    overrides: SetOpt = None,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
    report: Annotated[bool, typer.Option(help="Write OUT/report.html at the end.")] = True,
    force: ForceOpt = False,
) -> None:
    """Run experiment NAME over seeds x conditions; finished trials are kept on restart.

    Each trial's record goes to OUT/trials/<trial_id>.json as soon as it finishes, its
    run directory to OUT/runs/<trial_id>/; the per-condition means with 95 % confidence
    intervals go to OUT/summary.csv and OUT/metrics.json.
    """
    exp = _experiment(name)
    if backend not in BACKENDS:
        raise typer.BadParameter(
            f"expected one of {', '.join(BACKENDS)}, got {backend!r}", param_hint="--backend"
        )
    if address is not None and backend != "ray":
        raise typer.BadParameter("--address needs --backend ray", param_hint="--address")
    seed_list = parse_seeds(seeds)
    cond_list = None
    if conditions is not None:
        cond_list = [c.strip() for c in conditions.split(",") if c.strip()]
        available = list(exp.conditions) or [registry.DEFAULT_CONDITION]
        unknown = [c for c in cond_list if c not in available]
        if unknown or not cond_list:
            raise typer.BadParameter(
                f"experiment {name!r} has conditions {', '.join(available)}; got {conditions!r}",
                param_hint="--conditions",
            )
    cfg = resolve_config(exp.config_cls, config, overrides or ())
    out_dir = out if out is not None else Path("runs") / f"sweep-{name}"
    with _interruptible(out_dir, sweep=True):
        result = registry.sweep_experiment(
            exp, cfg, seed_list, out_dir, conditions=cond_list, backend=backend,
            n_workers=workers, address=address, progress=progress, console=False, force=force)
    from sporadic.report.terminal import sweep_summary

    page = _report(out_dir, f"Sweep of {name}") if report else None
    typer.echo(sweep_summary(out_dir, n_run=result.n_run, n_skipped=result.n_skipped,
                             report=page), nl=False)


def _add_experiment_command(exp: registry.Experiment) -> None:
    def command(
        out: Annotated[Path, typer.Option(help="Run directory to write.")] = Path("runs")
        / exp.name,
        config: ConfigOpt = None,
        overrides: Annotated[list[str] | None, _set_opt(exp.config_cls)] = None,
        show_config: Annotated[
            bool, typer.Option(help="Print the config fields and defaults, then exit.")
        ] = False,
        report: Annotated[bool, typer.Option(help="Write OUT/report.html at the end.")] = True,
        json_out: JsonOpt = False,
        force: ForceOpt = False,
    ) -> None:
        if show_config:
            _show_config(exp)
            return
        cfg = resolve_config(exp.config_cls, config, overrides or ())
        t0 = time.perf_counter()
        with _interruptible(out, sweep=False):
            metrics = registry.run_experiment(exp, cfg, out, force=force)
        wall = time.perf_counter() - t0
        page = _report(out, f"sporadic {exp.name}", exp) if report else None
        if json_out:
            # the file itself, so that a script reads exactly what the run recorded
            typer.echo((out / "metrics.json").read_text(encoding="utf-8").rstrip("\n"))
            return
        from sporadic.report.terminal import terminal_summary

        typer.echo(terminal_summary(exp.name, metrics, out, report=page, what=exp.help,
                                    wall_s=wall), nl=False)

    command.__doc__ = (
        f"{exp.help or 'Run experiment ' + exp.name + '.'}\n\n"
        f"Runs {exp.name} once into the run directory OUT (config, metrics.json, figures/, "
        "video/, models/, run.log, report.html)."
    )
    app.command(exp.name)(command)


_LOAD_ERRORS = registry.load_experiment_modules()
for _exp in registry.experiments():
    _add_experiment_command(_exp)


def _error_line(text: str) -> None:
    typer.echo(" ".join(text.split()), err=True)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI on ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    for module, err in _LOAD_ERRORS.items():
        _error_line(
            f"sporadic: warning: experiment module {module} failed to import "
            f"({type(err).__name__}: {err}); its commands are missing"
        )
    command = typer.main.get_command(app)
    try:
        rv = command.main(
            args=list(argv) if argv is not None else None,
            prog_name="sporadic",
            standalone_mode=False,
        )
    except _USAGE_ERROR as err:
        ctx = getattr(err, "ctx", None)
        path = ctx.command_path if ctx is not None else "sporadic"
        if type(err).__name__ == "NoArgsIsHelpError":
            typer.echo(err.format_message(), err=True)
            return 2
        _error_line(f"{path}: error: {err.format_message()} (see '{path} --help')")
        return 2
    except (ConfigError, RunDirError) as err:
        _error_line(f"sporadic: error: {err}")
        return 2
    except SweepError as err:
        _error_line(f"sporadic: sweep failed: {err}")
        for trial_id, tb in list(err.failures.items())[:1]:
            typer.echo(f"--- first failure, {trial_id}:\n{tb}", err=True)
        return 1
    except _Interrupted as err:
        _error_line(str(err))
        return 130
    except (typer.Abort, KeyboardInterrupt):
        _error_line("sporadic: interrupted")
        return 130
    except _CLICK_EXCEPTION as err:
        _error_line(f"sporadic: error: {err.format_message()}")
        return int(getattr(err, "exit_code", 1))
    return rv if isinstance(rv, int) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
