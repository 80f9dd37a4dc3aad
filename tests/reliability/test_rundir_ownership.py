"""A run directory is owned by one run: the lock, foreign files, reruns, COMPLETE, report.

Each case asserts the exit code, the one line, and that nothing outside the run directory
changed (and, where the user had files, that they are byte for byte what they were).
"""

import json
import os
import signal
import time

import pytest

from sporadic.experiments.rundir import RunDir, RunDirBusy, RunDirError


def _complete(run):
    return json.loads((run / "COMPLETE").read_text())


def _wait_for(predicate, timeout):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.1)
    return False


def test_a_second_writer_fails_at_once_and_the_lock_dies_with_its_holder(
    main, cli_start, sandbox, one_line
):
    holder = cli_start("sleepy", "--out", sandbox.run, "--set", "seconds=120", "--no-report")
    assert _wait_for(lambda: (sandbox.run / "meta.json").exists(), 120), holder.communicate()
    sandbox.freeze()
    t0 = time.monotonic()
    code, err = main("sleepy", "--out", sandbox.run, "--no-report")
    assert time.monotonic() - t0 < 5
    assert code == 2
    one_line(err, str(sandbox.run), "in use by another run", f"pid {holder.pid}")
    assert sandbox.unchanged()
    meta = json.loads((sandbox.run / "meta.json").read_text())
    assert meta["pid"] == holder.pid  # the second writer touched nothing in the run either
    os.killpg(holder.pid, signal.SIGKILL)
    holder.communicate()
    # the kernel dropped the lock with the process: the next run takes the directory over
    code, err = main("sleepy", "--out", sandbox.run, "--no-report")
    assert code == 0, err
    assert RunDir.open(sandbox.run).is_complete
    assert sandbox.unchanged()


def test_two_rundirs_on_one_path_in_one_process_conflict(tmp_path):
    with RunDir(tmp_path / "r", console=False):
        with pytest.raises(RunDirBusy, match="in use by another run"):
            RunDir(tmp_path / "r", console=False)
    with RunDir(tmp_path / "r", console=False) as run:  # released on exit
        assert run.path == tmp_path / "r"


def test_a_directory_of_user_files_is_refused_unless_forced_and_never_loses_them(
    main, sandbox, one_line
):
    sandbox.run.mkdir()
    (sandbox.run / "thesis.tex").write_text("two years of work\n")
    (sandbox.run / "figures").mkdir()
    (sandbox.run / "figures" / "plot.png").write_bytes(b"\x89PNG mine")
    sandbox.freeze()
    before = {p: p.read_bytes() for p in sandbox.run.rglob("*") if p.is_file()}
    code, err = main("sleepy", "--out", sandbox.run, "--no-report")
    assert code == 2
    one_line(err, "refusing to write", "2 file(s) no sporadic run wrote", "figures/plot.png",
             "--force")
    assert {p: p.read_bytes() for p in sandbox.run.rglob("*") if p.is_file()} == before
    assert sorted(os.listdir(sandbox.run)) == ["figures", "thesis.tex"]
    assert sandbox.unchanged()
    # --force writes beside them, keeps them, and does not claim them as the run's
    code, err = main("sleepy", "--out", sandbox.run, "--no-report", "--force")
    assert code == 0, err
    assert all(p.read_bytes() == data for p, data in before.items())
    listed = _complete(sandbox.run)["files"]
    assert "thesis.tex" not in listed and "figures/plot.png" not in listed
    assert "metrics.json" in listed
    # a rerun without --force refuses again (the user's files are still there)...
    code, err = main("sleepy", "--out", sandbox.run, "--no-report")
    assert code == 2
    one_line(err, "run directory of sporadic", "thesis.tex")
    # ...and with it, replaces only the run's own files
    code, err = main("sleepy", "--out", sandbox.run, "--no-report", "--force")
    assert code == 0 and all(p.read_bytes() == data for p, data in before.items())
    assert sandbox.unchanged()


def test_a_rerun_into_a_finished_run_starts_clean(main, sandbox):
    assert main("sleepy", "--out", sandbox.run, "--no-report", "--set", "extra=stale.txt")[0] == 0
    assert (sandbox.run / "models" / "stale.txt").exists()
    first = json.loads((sandbox.run / "meta.json").read_text())["run_id"]
    sandbox.freeze()
    code, err = main("sleepy", "--out", sandbox.run, "--no-report", "--set", "seed=3")
    assert code == 0, err
    assert not (sandbox.run / "models" / "stale.txt").exists()
    done = _complete(sandbox.run)
    assert "models/stale.txt" not in done["files"]
    assert json.loads((sandbox.run / "metrics.json").read_text())["square"] == 9
    assert json.loads((sandbox.run / "meta.json").read_text())["run_id"] != first
    assert sandbox.unchanged()


def test_a_rerun_into_an_interrupted_run_starts_clean_too(sandbox):
    with pytest.raises(RuntimeError), RunDir(sandbox.run, console=False) as run:
        run.write_text("models/half.npz", "half of a model")
        raise RuntimeError("killed")
    assert not (sandbox.run / "COMPLETE").exists()
    with RunDir(sandbox.run, console=False) as run:
        assert not (run.path / "models" / "half.npz").exists()
        run.write_metrics({"ok": 1})
    assert "models/half.npz" not in _complete(sandbox.run)["files"]


def test_a_user_file_added_to_a_finished_run_is_not_deleted_by_a_rerun(main, sandbox, one_line):
    assert main("sleepy", "--out", sandbox.run, "--no-report")[0] == 0
    (sandbox.run / "notes.md").write_text("what I saw in this run\n")
    sandbox.freeze()
    code, err = main("sleepy", "--out", sandbox.run, "--no-report")
    assert code == 2
    one_line(err, "notes.md", "--force")
    assert (sandbox.run / "notes.md").read_text() == "what I saw in this run\n"
    assert RunDir.open(sandbox.run).is_complete  # the earlier run was left as it was
    assert sandbox.unchanged()


def test_complete_is_written_only_by_the_run_that_holds_the_directory(tmp_path):
    run = RunDir(tmp_path / "r", console=False)
    run.release()
    with pytest.raises(RunDirError, match="no longer holds its lock"):
        run.mark_complete()
    other = RunDir(tmp_path / "r", console=False)  # a new run took the directory over
    assert not (tmp_path / "r" / "COMPLETE").exists()
    run._lock = other._lock  # even with a lock in hand, another run's meta is not ours
    with pytest.raises(RunDirError, match="written by another run"):
        run.mark_complete()
    run._lock = None
    other.mark_complete()
    assert RunDir.open(tmp_path / "r").is_complete
    other.release()


def test_report_on_a_directory_that_is_not_a_run_says_so_and_writes_nothing(
    main, sandbox, one_line
):
    sandbox.run.mkdir()
    (sandbox.run / "data.csv").write_text("a,b\n1,2\n")
    sandbox.freeze()
    before = sorted(os.listdir(sandbox.run))
    code, err = main("report", sandbox.run)
    assert code == 2
    one_line(err, "is not a run directory", str(sandbox.run))
    assert sorted(os.listdir(sandbox.run)) == before
    assert sandbox.unchanged()


def test_a_corrupt_metrics_file_is_reported_in_the_report_and_as_a_warning(main, sandbox):
    assert main("sleepy", "--out", sandbox.run, "--no-report")[0] == 0
    (sandbox.run / "metrics.json").write_text('{"slept": 0.0, "squ')
    sandbox.freeze()
    code, err = main("report", sandbox.run)
    assert code == 0
    warning = [line for line in err if "warning" in line]
    assert len(warning) == 1 and "metrics.json" in warning[0] and "not valid JSON" in warning[0]
    page = (sandbox.run / "report.html").read_text()
    assert "Unreadable files" in page and "metrics.json" in page
    assert sandbox.unchanged()


def test_the_real_command_refuses_a_foreign_directory(cli, sandbox, one_line):
    sandbox.run.mkdir()
    (sandbox.run / "keep.txt").write_text("mine\n")
    sandbox.freeze()
    proc = cli("sleepy", "--out", sandbox.run)
    assert proc.returncode == 2
    one_line(proc.stderr, "refusing to write", "keep.txt")
    assert os.listdir(sandbox.run) == ["keep.txt"]
    assert (sandbox.run / "keep.txt").read_text() == "mine\n"
    assert sandbox.unchanged()


def _killed_run(cli_start, sandbox):
    """A real `sporadic` run into sandbox.run, SIGKILLed mid-way: an interrupted run."""
    holder = cli_start("sleepy", "--out", sandbox.run, "--set", "seconds=120", "--no-report")
    assert _wait_for(lambda: (sandbox.run / "run.log").exists(), 120), holder.communicate()
    os.killpg(holder.pid, signal.SIGKILL)
    holder.communicate()
    assert not (sandbox.run / "COMPLETE").exists()
    return json.loads((sandbox.run / "meta.json").read_text())["run_id"]


def test_a_rerun_after_a_kill_takes_the_killed_runs_files_over_without_asking(
    cli, cli_start, sandbox
):
    first = _killed_run(cli_start, sandbox)
    sandbox.freeze()
    proc = cli("sleepy", "--out", sandbox.run, "--no-report")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((sandbox.run / "meta.json").read_text())["run_id"] != first
    assert json.loads((sandbox.run / "meta.json").read_text())["foreign"] == []
    assert sandbox.unchanged()


def test_a_user_file_dropped_into_an_interrupted_run_is_never_deleted_by_a_rerun(
    cli, cli_start, sandbox, one_line
):
    _killed_run(cli_start, sandbox)
    mine = {sandbox.run / "notes.md": b"what I saw before it died\n",
            sandbox.run / "figures" / "mine.png": b"\x89PNG my own plot"}
    for path, data in mine.items():
        path.write_bytes(data)
    sandbox.freeze()
    proc = cli("sleepy", "--out", sandbox.run, "--no-report")
    assert proc.returncode == 2
    one_line(proc.stderr, "refusing to write", "2 file(s) no sporadic run wrote",
             "figures/mine.png", "notes.md", "--force")
    assert all(p.read_bytes() == data for p, data in mine.items())
    assert not RunDir.open(sandbox.run).is_complete  # the refused run changed nothing
    # --force runs beside them: the killed run's files replaced, the user's kept, unlisted
    proc = cli("sleepy", "--out", sandbox.run, "--no-report", "--force")
    assert proc.returncode == 0, proc.stderr
    assert all(p.read_bytes() == data for p, data in mine.items())
    listed = _complete(sandbox.run)["files"]
    assert "notes.md" not in listed and "figures/mine.png" not in listed
    assert "models/result.txt" in listed
    assert sandbox.unchanged()
