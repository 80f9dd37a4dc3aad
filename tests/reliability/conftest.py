"""Fixtures of the reliability tests: a sandbox whose every byte outside the run is watched.

``sandbox`` is a folder holding the run directory and the user's other files; a case
asserts its exit code, its one-line message and ``sandbox.unchanged()`` (no file outside
the run directory created, changed or removed). ``cli`` runs the real ``sporadic`` command
in a subprocess (with the test experiments of ``sleepy.py`` importable); ``main`` runs the
same entry point in this process, for the many cases that need no process of their own.
"""

import hashlib
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent


def snapshot(root: Path, skip: Path | None = None) -> dict[str, tuple]:
    """Every entry under ``root`` (not under ``skip``): kind, and content hash or link target."""
    out: dict[str, tuple] = {}
    for folder, dirs, names in os.walk(root):
        base = Path(folder)
        if skip is not None and (base == skip or skip in base.parents):
            dirs[:] = []
            continue
        for name in dirs + names:
            p = base / name
            rel = str(p.relative_to(root))
            if skip is not None and p == skip:
                continue
            if p.is_symlink():
                out[rel] = ("link", os.readlink(p))
            elif p.is_file():
                out[rel] = ("file", hashlib.sha256(p.read_bytes()).hexdigest())
    return out


class Sandbox:
    """A folder with a run directory ``run`` in it and an ``outside`` file a link may aim at."""

    def __init__(self, root: Path):
        self.root = root
        self.run = root / "run"
        self.outside = root / "outside.txt"
        self.outside.write_text("the user's file outside any run directory\n")
        self._before: dict[str, tuple] | None = None

    def freeze(self) -> None:
        """Remember everything outside the run directory (call after setting the case up)."""
        self._before = snapshot(self.root, skip=self.run)

    def unchanged(self) -> bool:
        assert self._before is not None, "call sandbox.freeze() after the setup"
        return snapshot(self.root, skip=self.run) == self._before


@pytest.fixture
def sandbox(tmp_path):
    return Sandbox(tmp_path)


def _sporadic() -> list[str]:
    script = Path(sys.executable).parent / "sporadic"
    return [str(script)] if script.exists() else [sys.executable, "-m", "sporadic.cli"]


def cli_env() -> dict[str, str]:
    return {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(filter(None, [str(HERE), os.environ.get("PYTHONPATH")])),
        "SPORADIC_EXPERIMENTS": "sleepy",
        "MPLBACKEND": "Agg",
        "OPENBLAS_NUM_THREADS": "1",
        "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
    }


def cli_command(*args) -> list[str]:
    return [*_sporadic(), *map(str, args)]


@pytest.fixture
def cli():
    """Run ``sporadic ARGS`` in a subprocess; returns the CompletedProcess."""

    def run(*args, timeout=300):
        return subprocess.run(cli_command(*args), capture_output=True, text=True,
                              timeout=timeout, env=cli_env())

    return run


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.fixture
def cli_start():
    """Start ``sporadic ARGS`` in a subprocess of its own session (a process group to signal)."""
    started = []

    def start(*args):
        # Ctrl-C as at a terminal: the command starts with SIGINT at its default even when
        # this test runs under a parent that ignores it (a background job of a shell without
        # job control, as `make test &` is), since an ignored SIGINT is inherited by exec
        proc = subprocess.Popen(cli_command(*args), stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, env=cli_env(),
                                start_new_session=True, preexec_fn=_default_sigint)
        started.append(proc)
        return proc

    yield start
    for proc in started:
        if proc.poll() is None:
            os.killpg(proc.pid, 9)
        proc.communicate()


@pytest.fixture
def main(capsys, monkeypatch):
    """Run the CLI's entry point in this process; returns (exit code, stderr lines)."""
    monkeypatch.syspath_prepend(str(HERE))
    import sleepy  # noqa: F401 - registers the test experiments

    from sporadic import cli as cli_module
    from sporadic.experiments import registry

    if "sleepy" not in {c.name for c in cli_module.app.registered_commands}:
        cli_module._add_experiment_command(registry.get("sleepy"))

    def run(*args):
        capsys.readouterr()
        code = cli_module.main([str(a) for a in args])
        err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
        return code, err

    return run


def _one_line(lines: list[str] | str, *needles: str) -> str:
    """The single stderr line, holding every needle and no traceback."""
    if isinstance(lines, str):
        lines = [line for line in lines.splitlines() if line.strip()]
    assert len(lines) == 1, lines
    assert "Traceback" not in lines[0]
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


@pytest.fixture
def one_line():
    """``one_line(stderr_lines_or_text, *needles)``: assert ONE line holding every needle."""
    return _one_line
