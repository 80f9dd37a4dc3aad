"""Nothing follows a link out of a run directory, reading or writing.

A crafted run directory holds symbolic links to a file outside it (``outside.txt`` of the
sandbox, standing for ``/etc/passwd`` or the user's thesis). A run refuses the directory in
one line; the report skips the links (and says so) instead of embedding their targets; the
RunDir API refuses to read or write through them. The target is never changed or shown.
"""

import os

import pytest

from sporadic.experiments.rundir import RunDir, RunDirError

SECRET = "the user's file outside any run directory"


def _finished_run(main, sandbox):
    assert main("sleepy", "--out", sandbox.run, "--no-report")[0] == 0


@pytest.mark.parametrize("link", ["figures/fig5.png", "figures", "models/result.txt",
                                  "metrics.json", ".lock"])
def test_a_run_refuses_a_directory_holding_a_link(main, sandbox, one_line, link):
    _finished_run(main, sandbox)
    target = sandbox.outside if link != "figures" else sandbox.root
    path = sandbox.run / link
    if path.is_dir():
        for p in sorted(path.rglob("*"), reverse=True):
            p.unlink() if p.is_file() else p.rmdir()
        path.rmdir()
    elif path.exists():
        path.unlink()
    path.symlink_to(target)
    sandbox.freeze()
    code, err = main("sleepy", "--out", sandbox.run, "--no-report")
    assert code == 2
    one_line(err, "symbolic link", link)
    assert os.readlink(path) == str(target)
    assert sandbox.unchanged()  # the target (and everything else outside) as it was


@pytest.mark.parametrize("name", ["notes.txt", "table.csv", "figures/fig5.txt",
                                  "figures/fig5.png", "config.toml"])
def test_the_report_does_not_embed_a_linked_file(main, sandbox, name):
    _finished_run(main, sandbox)
    (sandbox.run / "figures" / "fig5.png").write_bytes(b"\x89PNG")  # a figure with a caption
    path = sandbox.run / name
    if path.exists():
        path.unlink()
    path.symlink_to(sandbox.outside)
    if name == "config.toml":
        (sandbox.run / "config.json").unlink()  # the report would show the TOML then
    sandbox.freeze()
    code, err = main("report", sandbox.run)
    assert code == 0
    page = (sandbox.run / "report.html").read_text()
    assert SECRET not in page
    assert any("skipped the symbolic link" in line and name in line for line in err), err
    assert sandbox.unchanged()


def test_the_api_neither_reads_nor_writes_through_links(tmp_path):
    outside = tmp_path / "outside.txt"
    outside.write_text(SECRET)
    run = RunDir(tmp_path / "run", console=False)
    (run.path / "figures" / "fig.png").symlink_to(outside)
    (run.path / "models" / "sub").symlink_to(tmp_path, target_is_directory=True)
    for call in (lambda: run.write_text("figures/fig.png", "x"),
                 lambda: run.write_text("models/sub/evil.txt", "x"),
                 lambda: run.read_text("figures/fig.png"),
                 lambda: run.read_json("figures/fig.png"),
                 lambda: run.figure_path("fig"),
                 lambda: run.atomic_path("figures/fig.png").__enter__()):
        with pytest.raises(RunDirError, match="symbolic link"):
            call()
    assert outside.read_text() == SECRET
    assert not (tmp_path / "evil.txt").exists()
    with pytest.raises(ValueError, match="relative to the run directory"):
        run.write_text("../outside.txt", "x")
    assert outside.read_text() == SECRET
    run.release()


def test_the_real_command_refuses_a_linked_figure(cli, sandbox, one_line):
    sandbox.run.mkdir()
    (sandbox.run / "figures").mkdir()
    (sandbox.run / "figures" / "samples.png").symlink_to(sandbox.outside)
    sandbox.freeze()
    proc = cli("sleepy", "--out", sandbox.run)
    assert proc.returncode == 2
    one_line(proc.stderr, "symbolic link", "figures/samples.png")
    assert sandbox.unchanged()
