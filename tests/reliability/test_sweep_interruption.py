"""A sweep cleans up after itself: Ctrl-C, a killed driver, a second sweep, the resume.

Real processes: ``sporadic sweep sleepy`` runs in a subprocess with two local workers; the
test experiment writes every execution to a ledger (seed and pid) before it sleeps, so the
test knows which worker processes ran and how often each trial ran.
"""

import json
import os
import signal
import time

import pytest

SEEDS = 6


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is dead for our purposes
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(") ")[-1][0] != "Z"
    except OSError:
        return False


def _ledger(folder):
    runs = {}
    for path in folder.glob("*.txt"):
        for line in path.read_text().splitlines():
            seed, pid = map(int, line.split())
            runs.setdefault(seed, []).append(pid)
    return runs


def _records(out):
    """The trial records (not the hidden temporaries of a write in progress)."""
    folder = out / "trials"
    return sorted(p for p in folder.glob("*.json") if not p.name.startswith(".")) if (
        folder.is_dir()) else []


def _start_sweep(cli_start, sandbox, seconds):
    ledger = sandbox.root / "ledger"
    proc = cli_start("sweep", "sleepy", "--seeds", SEEDS, "--workers", 2, "--out", sandbox.run,
                     "--no-progress", "--no-report", "--set", f"seconds={seconds}",
                     "--set", f"ledger={ledger}")
    return proc, ledger


def _wait_for(predicate, timeout, proc=None):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        if proc is not None and proc.poll() is not None:
            return predicate()
        time.sleep(0.1)
    return False


SECONDS = 3.0
"""Each trial's sleep: 6 trials on 2 workers take 9 s, time to interrupt them mid-way."""


def _resume(cli, sandbox, ledger):
    """The same command again (another config would be other trials, not a resume)."""
    before = {s: len(p) for s, p in _ledger(ledger).items()}
    done_before = {json.loads(p.read_text())["trial"]["seed"] for p in _records(sandbox.run)}
    proc = cli("sweep", "sleepy", "--seeds", SEEDS, "--workers", 2, "--out", sandbox.run,
               "--no-progress", "--no-report", "--set", f"seconds={SECONDS}", "--set",
               f"ledger={ledger}")
    return proc, before, done_before


@pytest.mark.parametrize("how", ["ctrl-c", "sigkill"])
def test_interrupted_sweep_leaves_no_worker_and_resumes_each_unfinished_trial_once(
    cli, cli_start, sandbox, how
):
    sandbox.freeze()
    proc, ledger = _start_sweep(cli_start, sandbox, seconds=SECONDS)
    try:
        # a trial finished and two more started: a resume has both kinds to tell apart
        assert _wait_for(lambda: _records(sandbox.run) and len(_ledger(ledger)) >= 3, 120,
                         proc), proc.communicate()
        workers = {pid for pids in _ledger(ledger).values() for pid in pids}
        t0 = time.monotonic()
        if how == "ctrl-c":
            os.killpg(proc.pid, signal.SIGINT)  # what a terminal sends to the whole group
        else:
            os.kill(proc.pid, signal.SIGKILL)  # the driver alone; its workers must notice
        out, err = proc.communicate(timeout=30)
        assert time.monotonic() - t0 < 15
        if how == "ctrl-c":
            assert proc.returncode == 130, err
            lines = [ln for ln in err.splitlines() if ln.strip()]
            assert len(lines) == 1 and "interrupted" in lines[0] and "Traceback" not in err, err
        else:
            assert proc.returncode == -signal.SIGKILL
        assert _wait_for(lambda: not any(_alive(p) for p in workers), 10), workers
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert not (sandbox.run / "COMPLETE").exists()
    resumed, before, done_before = _resume(cli, sandbox, ledger)
    assert 0 < len(done_before) < SEEDS, done_before
    assert resumed.returncode == 0, resumed.stderr
    after = _ledger(ledger)
    for seed in range(SEEDS):
        ran = len(after.get(seed, [])) - before.get(seed, 0)
        assert ran == (0 if seed in done_before else 1), (seed, before, after, done_before)
    assert len(_records(sandbox.run)) == SEEDS
    assert (sandbox.run / "COMPLETE").exists()
    assert f"{SEEDS} trials" in resumed.stdout
    # nothing but the run directory and the ledger (which the trials write) changed
    assert sandbox.unchanged() or set(os.listdir(sandbox.root)) == {
        "run", "ledger", "outside.txt"}


def test_a_second_sweep_into_the_same_directory_fails_at_once(cli, cli_start, sandbox, one_line):
    proc, ledger = _start_sweep(cli_start, sandbox, seconds=60.0)
    try:
        assert _wait_for(lambda: len(_ledger(ledger)) >= 1, 120, proc)
        t0 = time.monotonic()
        second = cli("sweep", "sleepy", "--seeds", 2, "--out", sandbox.run, "--no-progress")
        assert second.returncode == 2, second.stderr
        one_line(second.stderr, str(sandbox.run), "in use by another run", f"pid {proc.pid}")
        assert time.monotonic() - t0 < 60  # the command's start-up; no waiting on the lock
    finally:
        os.killpg(proc.pid, signal.SIGINT)
        proc.communicate(timeout=60)
