import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from sporadic.experiments._provenance import _commit
from sporadic.experiments.config import resolve_config
from sporadic.experiments.rundir import (
    RunDir,
    atomic_open,
    atomic_path,
    atomic_write_bytes,
    atomic_write_json,
    atomic_write_text,
    json_ready,
)


@dataclass(frozen=True)
class Section:
    rate: float = 0.5


@dataclass(frozen=True)
class Cfg:
    seed: int = 1
    label: str | None = None
    section: Section = field(default_factory=Section)


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if ".tmp" in p.name)


def test_layout_is_created(tmp_path):
    with RunDir(tmp_path / "a" / "run", console=False) as run:
        for sub in ("figures", "video", "models"):
            assert (run.path / sub).is_dir()
        meta = json.loads((run.path / "meta.json").read_text())
        assert meta["pid"] == os.getpid()
        # the versions a run's numbers depend on, as installed
        import importlib.metadata

        assert meta["packages"]["numpy"] == importlib.metadata.version("numpy")
        assert meta["packages"]["numba"] == importlib.metadata.version("numba")
        assert set(meta["packages"]) >= {"scipy", "mujoco", "ray"}
        assert run.path.is_absolute()
    assert run.is_complete


def _git(cwd, *args):
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, check=True)


def test_meta_records_the_git_commit_of_the_source(tmp_path):
    src = Path(__file__).resolve().parents[2] / "src" / "sporadic" / "experiments"
    head = _git(src, "rev-parse", "HEAD").stdout.strip()
    dirty = _git(src, "status", "--porcelain", "--untracked-files=no").stdout.strip()
    with RunDir(tmp_path / "run", console=False) as run:
        meta = json.loads((run.path / "meta.json").read_text())
    assert meta["commit"] == (f"{head}+dirty" if dirty else head)


def test_commit_marks_changed_files_dirty_and_is_none_outside_git(tmp_path, monkeypatch):
    repo = tmp_path / "repo"
    repo.mkdir()
    _git(repo, "init", "-q")
    (repo / "a.py").write_text("x = 1\n")
    _git(repo, "add", "a.py")
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "one")
    head = _git(repo, "rev-parse", "HEAD").stdout.strip()
    assert len(head) == 40
    assert _commit(repo) == head
    (repo / "new.txt").write_text("untracked files do not count\n")
    assert _commit(repo) == head
    (repo / "a.py").write_text("x = 2\n")
    assert _commit(repo) == head + "+dirty"
    outside = tmp_path / "plain"
    outside.mkdir()
    monkeypatch.setenv("GIT_CEILING_DIRECTORIES", str(tmp_path))  # no repo above tmp_path
    assert _commit(outside) is None


def test_complete_marker_only_on_clean_exit(tmp_path):
    with pytest.raises(RuntimeError), RunDir(tmp_path / "r", console=False) as run:
        run.write_metrics({"x": 1})
        raise RuntimeError("crash")
    assert not run.is_complete
    assert not (tmp_path / "r" / "COMPLETE").exists()
    assert json.loads((tmp_path / "r" / "metrics.json").read_text()) == {"x": 1}


def test_restarting_a_run_removes_its_complete_marker(tmp_path):
    with RunDir(tmp_path / "r", console=False):
        pass
    assert RunDir.open(tmp_path / "r").is_complete
    run = RunDir(tmp_path / "r", console=False)  # a new attempt begins
    assert not run.is_complete
    run.mark_complete()
    marker = json.loads((tmp_path / "r" / "COMPLETE").read_text())
    assert "meta.json" in marker["files"]


def test_open_is_read_only_and_creates_nothing(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        RunDir.open(tmp_path / "missing")
    assert not (tmp_path / "missing").exists()
    (tmp_path / "plain").mkdir()
    run = RunDir.open(tmp_path / "plain")
    assert not run.is_complete
    assert not (tmp_path / "plain" / "figures").exists()
    with pytest.raises(PermissionError, match="read-only"):
        run.write_text("x.txt", "x")


def test_corrupt_marker_is_not_complete(tmp_path):
    run = RunDir(tmp_path / "r", console=False)
    (run.path / "COMPLETE").write_text('{"completed_at": ')
    assert not run.is_complete


def test_writes_stay_inside_the_run(tmp_path):
    run = RunDir(tmp_path / "r", console=False)
    assert run.write_text("sub/dir/a.txt", "hi").read_text() == "hi"
    assert run.write_bytes(run.path / "b.bin", b"\x00\x01").read_bytes() == b"\x00\x01"
    for bad in ("../escape.txt", "/etc/passwd", ""):
        with pytest.raises(ValueError, match="relative to the run directory"):
            run.write_text(bad, "x")
    assert not (tmp_path / "escape.txt").exists()


def test_media_paths(tmp_path):
    run = RunDir(tmp_path / "r", console=False)
    assert run.figure_path("fig5") == run.path / "figures" / "fig5.png"
    assert run.figure_path("fig5.svg").name == "fig5.svg"
    assert run.video_path("observed") == run.path / "video" / "observed.mp4"
    assert run.model_path("skills.npz") == run.path / "models" / "skills.npz"
    for bad in ("../x", "a/b", ""):
        with pytest.raises(ValueError, match="plain file name"):
            run.figure_path(bad)


def test_save_figure_writes_a_png_and_caption_atomically(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run = RunDir(tmp_path / "r", console=False)
    fig, ax = plt.subplots(figsize=(2, 2))
    ax.plot([0, 1], [1, 0])
    path = run.save_figure(fig, "line", caption="A falling line.", dpi=50)
    plt.close(fig)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (run.figures_dir / "line.txt").read_text() == "A falling line."
    assert _leftovers(run.figures_dir) == []


def test_config_saved_as_toml_and_json_and_loaded_back(tmp_path):
    cfg = Cfg(seed=4, label=None, section=Section(rate=0.25))
    run = RunDir(tmp_path / "r", console=False)
    run.save_config(cfg)
    assert run.load_config(Cfg) == cfg
    assert resolve_config(Cfg, toml_path=run.config_path) == cfg
    assert json.loads((run.path / "config.json").read_text())["label"] is None


def test_metrics_write_update_and_numpy_values(tmp_path):
    run = RunDir(tmp_path / "r", console=False)
    run.write_metrics({"a": np.float32(0.5), "arr": np.arange(3), "nan": float("nan")})
    run.update_metrics(b=2)
    assert run.metrics() == {"a": 0.5, "arr": [0, 1, 2], "nan": None, "b": 2}
    with pytest.raises(TypeError, match="cannot write object as JSON"):
        run.write_metrics({"bad": object()})
    assert run.metrics()["b"] == 2  # the failed write changed nothing


def test_json_ready_rejects_non_string_keys():
    with pytest.raises(TypeError, match="JSON keys must be str"):
        json_ready({(1, 2): 3})


def test_logger_writes_the_log_file_and_the_console(tmp_path, capsys):
    run = RunDir(tmp_path / "r", console=True)
    run.logger.info("trained %d skills", 7)
    run.logger.debug("hidden at INFO level")
    run.close()
    text = (run.path / "run.log").read_text()
    assert "INFO" in text and "trained 7 skills" in text
    assert "hidden" not in text
    assert "trained 7 skills" in capsys.readouterr().err


def test_logger_handlers_are_closed_on_exit(tmp_path):
    with RunDir(tmp_path / "r", console=False) as run:
        logger = run.logger
        logger.info("hello")
    assert logger.handlers == []
    assert "run complete" in (run.path / "run.log").read_text()


# ----------------------------------------------------------------------------- atomicity


def test_atomic_writes_replace_whole_files(tmp_path):
    target = tmp_path / "f.json"
    atomic_write_json(target, {"v": 1})
    atomic_write_json(target, {"v": 2})
    assert json.loads(target.read_text()) == {"v": 2}
    atomic_write_text(tmp_path / "t.txt", "é\n")
    assert (tmp_path / "t.txt").read_text(encoding="utf-8") == "é\n"
    assert _leftovers(tmp_path) == []


def test_atomic_write_respects_the_umask(tmp_path):
    path = atomic_write_bytes(tmp_path / "b", b"x")
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask


def test_crash_before_the_rename_leaves_the_old_file_and_no_temp(tmp_path, monkeypatch):
    target = tmp_path / "metrics.json"
    atomic_write_json(target, {"old": True})

    def crash(*_args):
        raise OSError("disk vanished")

    monkeypatch.setattr(os, "fsync", crash)
    with pytest.raises(OSError, match="disk vanished"):
        atomic_write_json(target, {"new": True})
    assert json.loads(target.read_text()) == {"old": True}
    assert _leftovers(tmp_path) == []


def test_exception_mid_write_leaves_the_old_file_and_no_temp(tmp_path):
    target = tmp_path / "data.bin"
    target.write_bytes(b"old")
    with pytest.raises(KeyboardInterrupt), atomic_open(target, "wb") as fh:
        fh.write(b"half of the new")
        raise KeyboardInterrupt
    assert target.read_bytes() == b"old"
    assert _leftovers(tmp_path) == []


def test_atomic_path_for_writers_that_want_a_filename(tmp_path):
    target = tmp_path / "plot.png"
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".png" and tmp != target
        tmp.write_bytes(b"png")
    assert target.read_bytes() == b"png"
    with pytest.raises(FileNotFoundError, match="nothing was written"), atomic_path(target) as tmp:
        tmp.unlink()
    with pytest.raises(ValueError), atomic_path(target) as tmp:
        tmp.write_bytes(b"partial")
        raise ValueError("writer failed")
    assert target.read_bytes() == b"png"
    assert _leftovers(tmp_path) == []


def test_killed_writer_never_leaves_a_half_file(tmp_path):
    """SIGKILL a process in the middle of an atomic write: the old file stays whole."""
    target = tmp_path / "big.txt"
    old = "old content\n" * 100
    target.write_text(old)
    ready = tmp_path / "ready"
    code = textwrap.dedent(
        f"""
        import time
        from pathlib import Path
        from sporadic.experiments.rundir import atomic_open
        with atomic_open({str(target)!r}) as fh:
            fh.write("new " * 100000)
            fh.flush()
            Path({str(ready)!r}).write_text("1")
            time.sleep(60)
            fh.write("end")
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", code], start_new_session=True)
    try:
        deadline = time.monotonic() + 30
        while not ready.exists():
            assert proc.poll() is None, "writer exited early"
            assert time.monotonic() < deadline, "writer never got going"
            time.sleep(0.02)
        temps = [tmp_path / n for n in _leftovers(tmp_path)]
        assert len(temps) == 1 and temps[0].stat().st_size >= 400000  # mid-write
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert target.read_text() == old
    # What a killed writer leaves is a hidden temporary file, never the target.
    assert all(n.startswith(".big.") for n in _leftovers(tmp_path))
