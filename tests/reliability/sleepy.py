"""A test-only experiment for the reliability tests: it sleeps, and counts its executions.

Imported by the CLI subprocesses through ``SPORADIC_EXPERIMENTS=sleepy`` with this folder
on ``PYTHONPATH``. Every execution appends ``<seed> <pid>`` to ``ledger/<seed>.txt`` before
it sleeps, so a test can count how often each trial ran and which process ran it.
"""

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from sporadic.experiments import registry
from sporadic.experiments.limits import Limits, at_least, check_limits


@dataclass(frozen=True)
class SleepyConfig:
    seed: int = 0
    """Seed of the trial."""
    seconds: float = 0.0
    """Seconds the trial sleeps."""
    ledger: str = ""
    """Folder the trial's executions are written to ("" = none)."""
    extra: str = ""
    """Name of one more file to write in models/ ("" = none)."""

    LIMITS: ClassVar[Limits] = {"seed": at_least(0), "seconds": at_least(0)}

    def __post_init__(self) -> None:
        check_limits(self)


def sleepy(config: SleepyConfig, run) -> dict:
    """Sleep for ``seconds``, recording each execution in the ledger."""
    if config.ledger:
        ledger = Path(config.ledger)
        ledger.mkdir(parents=True, exist_ok=True)
        with (ledger / f"{config.seed}.txt").open("a") as fh:
            fh.write(f"{config.seed} {os.getpid()}\n")
    time.sleep(config.seconds)
    run.write_text("models/result.txt", f"slept {config.seconds}\n")
    if config.extra:
        run.write_text(f"models/{config.extra}", "written by this run\n")
    return {"slept": config.seconds, "square": config.seed**2}


# replace: pytest imports this file as tests.reliability.sleepy, the CLI as sleepy
registry.register("sleepy", sleepy, config=SleepyConfig, replace=True)
