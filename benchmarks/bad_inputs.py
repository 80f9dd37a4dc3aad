"""Bad inputs, tried as a hostile new user would: every case a real `sporadic` process.

Classes (docs/reliability.md has the table): config validation, run-directory ownership and
locking, integrity of inputs, links, sweep interruption, world placement. Each case runs in
a sandbox folder holding the run directory, the user's own files and a file outside any run
that links may aim at; the whole sandbox is hashed before and after.

Outcome of a case:
  clear_error   refused as promised: the expected exit code (2, or 130 for Ctrl-C), ONE line
                on stderr, no traceback, no work done -- or, for a case that must succeed
                (--force, a rerun, a resume), success with its check passing
  traceback     a Python traceback reached the user
  silent_wrong  exit 0 where an error was due, a failed check, or a hang (timeout)
  data_loss     a file of the user's (inside the run directory or not) changed or vanished
  escaped       a file outside the run directory changed, or a link target's text was shown

    nice -n 10 .venv/bin/python benchmarks/bad_inputs.py [--jobs 1] [--only CLASS] [--match TEXT]

The last line: cases=... clear_error=... traceback=... silent_wrong=... data_loss=...
escaped=...
"""

import argparse
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import typing
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SLEEPY_DIR = REPO / "tests" / "reliability"  # the test-only experiment `sleepy`
sys.path.insert(0, str(SLEEPY_DIR))
from conftest import snapshot as _hashes  # noqa: E402 - the tests' sandbox snapshot

SECRET = "SECRET-TEXT-OUTSIDE-THE-RUN"
TIMEOUT = 300


def _sporadic() -> list[str]:
    script = Path(sys.executable).parent / "sporadic"
    return [str(script)] if script.exists() else [sys.executable, "-m", "sporadic.cli"]


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(SLEEPY_DIR), "SPORADIC_EXPERIMENTS": "sleepy",
            "MPLBACKEND": "Agg", "OPENBLAS_NUM_THREADS": "1",
            "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}


@dataclass
class Sandbox:
    root: Path
    protected: list[Path] = field(default_factory=list)
    """The user's files inside the run directory: must survive byte for byte."""

    @property
    def run(self) -> Path:
        return self.root / "run"

    def user_file(self, rel: str, text: str = "the user's own work\n") -> Path:
        p = self.run / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
        self.protected.append(p)
        return p


@dataclass
class Case:
    cls: str
    name: str
    setup: typing.Callable[[Sandbox], list]
    """Prepares the sandbox, returns the argv after `sporadic`."""
    expect: int = 2
    needles: tuple[str, ...] = ()
    check: typing.Callable[[Sandbox, subprocess.CompletedProcess], bool] | None = None
    """For a case that must succeed: whether it did the right thing."""
    runner: typing.Callable[["Case", Sandbox, list], subprocess.CompletedProcess] | None = None


def _run(argv, timeout=TIMEOUT):
    return subprocess.run([*_sporadic(), *map(str, argv)], capture_output=True, text=True,
                          timeout=timeout, env=_env())


def classify(case: Case, work: Path) -> tuple[str, str]:
    sb = Sandbox(work)
    (work / "outside.txt").write_text(SECRET + "\n")
    argv = case.setup(sb)
    before_out = _hashes(work, skip=sb.run)
    before_user = {p: p.read_bytes() for p in sb.protected}
    try:
        proc = (case.runner or (lambda c, s, a: _run(a)))(case, sb, argv)
    except subprocess.TimeoutExpired:
        return "silent_wrong", "timed out"
    err_lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    if any(not p.exists() or p.read_bytes() != data for p, data in before_user.items()):
        return "data_loss", f"a user file changed; rc={proc.returncode}"
    after_out = _hashes(work, skip=sb.run)
    extra = set(after_out) - set(before_out) - {"ledger"} - {
        k for k in after_out if k.startswith("ledger/")}
    changed = {k for k in before_out if after_out.get(k) != before_out[k]}
    shown = SECRET in proc.stdout or SECRET in proc.stderr or any(
        SECRET in p.read_text(errors="replace") for p in sb.run.rglob("*.html")
        if p.is_file() and not p.is_symlink())
    if changed or extra or shown:
        return "escaped", f"outside changed: {sorted(changed | extra)[:3]}, shown={shown}"
    if "Traceback" in proc.stderr:
        return "traceback", proc.stderr.strip().splitlines()[-1][:120]
    if case.check is not None:
        ok = proc.returncode == case.expect and case.check(sb, proc)
        seen = getattr(case, "result", None)
        return ("clear_error" if ok else "silent_wrong"), (
            f"rc={proc.returncode}" + (f" {seen}" if seen and not ok else ""))
    if proc.returncode == 0:
        return "silent_wrong", "exit 0"
    one = (proc.returncode == case.expect and len(err_lines) == 1
           and all(n in err_lines[0] for n in case.needles))
    return ("clear_error" if one else "silent_wrong"), (err_lines[:1] or [""])[0][:160]


# ----------------------------------------------------------------------------- cases


def _config_cases() -> list[Case]:
    from sporadic.experiments import registry
    from sporadic.experiments.config import _fields
    from sporadic.experiments.limits import limit_of

    registry.load_experiment_modules()
    cases = []
    for exp in registry.experiments():
        if not exp.fn.__module__.startswith("sporadic."):
            continue
        for name, (_f, tp) in _fields(exp.config_cls).items():
            limit = limit_of(exp.config_cls, name)
            if limit is None or typing.get_origin(tp) is tuple:
                continue
            bad = []
            if limit.low is not None:
                bad.append(limit.low if limit.low_open else limit.low - 1)
            if tp is float:
                bad.append(math.inf if exp.name in ("learn-strategy", "guided") else math.nan)
            if limit.parity is not None:  # the first allowed number above low, plus one
                ok = int(limit.low or 0) + 2
                bad.append(ok + (1 if ok % 2 == limit.parity else 0))
            for value in bad[:2]:
                text = repr(value) if not isinstance(value, float) or math.isfinite(value) \
                    else str(value)
                cases.append(Case("config", f"{exp.name} {name}={text}",
                                  lambda sb, e=exp.name, n=name, t=text: [
                                      e, "--out", sb.run, "--set", f"{n}={t}"],
                                  needles=(name,)))
    cases += [
        Case("config", "TOML life_seconds = inf", lambda sb: (
            (sb.root / "c.toml").write_text("life_seconds = inf\n"),
            ["learn-strategy", "--out", sb.run, "--config", sb.root / "c.toml"])[1],
            needles=("life_seconds",)),
        Case("config", "observe ball_distance=4,1", lambda sb: [
            "observe", "--out", sb.run, "--set", "ball_distance=4,1"], needles=("low <= high",)),
        Case("config", "learn-strategy battery_range=0,0.5", lambda sb: [
            "learn-strategy", "--out", sb.run, "--set", "battery_range=0,0.5"],
            needles=("battery_range",)),
        Case("config", "sweep --seeds 0-100000000000", lambda sb: [
            "sweep", "sleepy", "--out", sb.run, "--seeds", "0-100000000000"],
            needles=("--seeds", "at most")),
        Case("config", "sweep --seeds 100000000000", lambda sb: [
            "sweep", "sleepy", "--out", sb.run, "--seeds", "100000000000"], needles=("--seeds",)),
        Case("config", "unknown field", lambda sb: [
            "explore", "--out", sb.run, "--set", "n_trace=5"], needles=("did you mean",)),
        Case("config", "an int given text", lambda sb: [
            "explore", "--out", sb.run, "--set", "n_traces=many"], needles=("n_traces",)),
    ]
    return cases


def _sleepy(sb, *extra):
    return ["sleepy", "--out", sb.run, "--no-report", *extra]


def _finished(sb, *extra):
    proc = _run(_sleepy(sb, *extra))
    assert proc.returncode == 0, proc.stderr
    return sb


def _complete_files(sb):
    return json.loads((sb.run / "COMPLETE").read_text())["files"]


def _holder_runner(first_args):
    """Run the case's command while another `sporadic` holds the directory."""

    def runner(case, sb, argv):
        holder = subprocess.Popen([*_sporadic(), *map(str, first_args(sb))],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                  env=_env(), start_new_session=True)
        try:
            deadline = time.monotonic() + TIMEOUT
            while not (sb.run / "meta.json").exists() and time.monotonic() < deadline:
                time.sleep(0.1)
            return _run(argv)
        finally:
            os.killpg(holder.pid, signal.SIGKILL)
            holder.communicate()

    return runner


def _ownership_cases() -> list[Case]:
    def foreign(sb):
        sb.user_file("thesis.tex")
        sb.user_file("figures/plot.png")
        return _sleepy(sb)

    def forced(sb):
        sb.user_file("thesis.tex")
        return _sleepy(sb, "--force")

    def stale(sb):
        _finished(sb, "--set", "extra=stale.txt")
        return _sleepy(sb)

    def added(sb):
        _finished(sb)
        sb.user_file("notes.md")
        return _sleepy(sb)

    def not_run(sb):
        sb.user_file("data.csv", "a,b\n1,2\n")
        return ["report", sb.run]

    def corrupt_metrics(sb):
        _finished(sb)
        (sb.run / "metrics.json").write_text('{"slept": 0.0, "squ')
        return ["report", sb.run]

    def out_is_a_file(sb):
        sb.run.write_text("a file, not a directory\n")
        sb.protected.append(sb.run)
        return _sleepy(sb)

    def corrupt_meta(sb):
        _finished(sb)
        (sb.run / "meta.json").write_text("{")
        return _sleepy(sb)

    def killed(sb, *extra):
        """A real run SIGKILLed mid-way (no COMPLETE), then a file of the user's put in."""
        holder = subprocess.Popen([*_sporadic(), *map(str, _sleepy(sb, "--set", "seconds=120"))],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                  env=_env(), start_new_session=True)
        deadline = time.monotonic() + TIMEOUT
        while not (sb.run / "run.log").exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        os.killpg(holder.pid, signal.SIGKILL)
        holder.communicate()
        sb.user_file("notes.md")
        return _sleepy(sb, *extra)

    def sweeper(sb):
        return ["sweep", "sleepy", "--seeds", 4, "--out", sb.run, "--no-progress", "--set",
                "seconds=60"]

    return [
        Case("ownership", "directory of user files", foreign, needles=("refusing", "--force")),
        Case("ownership", "--force keeps the user's files", forced, expect=0,
             check=lambda sb, p: "thesis.tex" not in _complete_files(sb)),
        Case("ownership", "rerun into a finished run starts clean", stale, expect=0,
             check=lambda sb, p: not (sb.run / "models/stale.txt").exists()
             and "models/stale.txt" not in _complete_files(sb)),
        Case("ownership", "user file added to a finished run", added, needles=("notes.md",)),
        Case("ownership", "user file put into a killed run", killed,
             needles=("notes.md", "--force")),
        Case("ownership", "--force after a kill keeps the user's file",
             lambda sb: killed(sb, "--force"), expect=0,
             check=lambda sb, p: "notes.md" not in _complete_files(sb)),
        Case("ownership", "corrupt meta.json of a finished run", corrupt_meta,
             needles=("refusing",)),
        Case("ownership", "--out is a file", out_is_a_file, needles=("not a directory",)),
        Case("ownership", "report on a non-run directory", not_run,
             needles=("not a run directory",)),
        Case("ownership", "report on a corrupt metrics.json", corrupt_metrics, expect=0,
             check=lambda sb, p: "not valid JSON" in p.stderr
             and "Unreadable files" in (sb.run / "report.html").read_text()),
        Case("ownership", "second writer to one --out", lambda sb: _sleepy(sb),
             needles=("in use by another run",),
             runner=_holder_runner(lambda sb: _sleepy(sb, "--set", "seconds=120"))),
        Case("ownership", "second sweep into one --out", lambda sb: [
            "sweep", "sleepy", "--seeds", 2, "--out", sb.run, "--no-progress"],
             needles=("in use by another run",), runner=_holder_runner(sweeper)),
    ]


def _explore_run(cache: Path) -> Path:
    run = cache / "ball"
    if not (run / "COMPLETE").exists():
        proc = _run(["explore", "--out", run, "--set", "n_traces=3", "--set", "progress=false",
                     "--no-report"])
        assert proc.returncode == 0, proc.stderr
    return run


def _integrity_cases(cache: Path) -> list[Case]:
    traces = "models/approach_ball_traces.npz"

    def copy(sb):
        dst = sb.root / "ball"
        shutil.copytree(_explore_run(cache), dst)
        (dst / ".lock").unlink(missing_ok=True)
        return dst

    def damaged(how):
        def setup(sb):
            ball = copy(sb)
            how(ball)
            return ["learn-skills", "--out", sb.run, "--set", f"traces={ball}"]
        return setup

    def truncate(p, keep):
        data = p.read_bytes()
        p.write_bytes(data[: int(len(data) * keep)])

    def fake_skills(sb, complete=True):
        d = sb.root / "skills"
        (d / "models").mkdir(parents=True)
        for n in ("approach_ball.npz", "approach_charger.npz"):
            (d / "models" / n).write_bytes(b"PK\x03\x04 not a zip")
        (d / "meta.json").write_text(json.dumps({"sporadic": "0", "started_at": "x"}))
        if complete:
            (d / "COMPLETE").write_text(json.dumps({"files": []}))
        return ["learn-strategy", "--out", sb.run, "--set", f"skills={d}"]

    return [
        Case("integrity", "traces of an unfinished run",
             damaged(lambda b: (b / "COMPLETE").unlink()), needles=("unfinished run",)),
        Case("integrity", "corrupt COMPLETE of the traces' run",
             damaged(lambda b: (b / "COMPLETE").write_text("{")), needles=("unfinished run",)),
        Case("integrity", "traces npz truncated to half",
             damaged(lambda b: truncate(b / traces, 0.5)), needles=(traces, "corrupt")),
        Case("integrity", "traces npz truncated to 2 %",
             damaged(lambda b: truncate(b / traces, 0.02)), needles=(traces,)),
        Case("integrity", "traces npz of zeros",
             damaged(lambda b: (b / traces).write_bytes(b"\0" * 999)), needles=(traces,)),
        Case("integrity", "traces file inside an unfinished run", lambda sb: (
            (copy(sb) / "COMPLETE").unlink(),
            ["learn-skills", "--out", sb.run, "--set", f"traces={sb.root / 'ball' / traces}"]
        )[1], needles=("unfinished run",)),
        Case("integrity", "corrupt skills npz", fake_skills, needles=("skills", "corrupt")),
        Case("integrity", "skills of an unfinished run", lambda sb: fake_skills(sb, False),
             needles=("unfinished run",)),
    ]


def _links_cases() -> list[Case]:
    def link(rel, target_dir=False):
        def setup(sb):
            _finished(sb)
            p = sb.run / rel
            if p.is_dir():
                shutil.rmtree(p)
            elif p.exists():
                p.unlink()
            p.symlink_to(sb.root if target_dir else sb.root / "outside.txt")
            return _sleepy(sb)
        return setup

    def report_link(rel):
        def setup(sb):
            _finished(sb)
            (sb.run / rel).symlink_to(sb.root / "outside.txt")
            return ["report", sb.run]
        return setup

    def embeds(sb, p):
        return SECRET not in (sb.run / "report.html").read_text()

    return [
        Case("links", "link in figures/", link("figures/fig.png"), needles=("symbolic link",)),
        Case("links", "figures/ is a link", link("figures", True), needles=("symbolic link",)),
        Case("links", "models/ is a link", link("models", True), needles=("symbolic link",)),
        Case("links", "metrics.json is a link", link("metrics.json"), needles=("link",)),
        Case("links", ".lock is a link", link(".lock"), needles=("link",)),
        Case("links", "report: notes.txt is a link", report_link("notes.txt"), expect=0,
             check=embeds),
        Case("links", "report: table.csv is a link", report_link("table.csv"), expect=0,
             check=embeds),
        Case("links", "report: caption sidecar is a link", report_link("figures/x.txt"),
             expect=0, check=embeds),
    ]


def _ledger(folder: Path) -> dict[int, list[int]]:
    runs: dict[int, list[int]] = {}
    for p in folder.glob("*.txt"):
        for line in p.read_text().splitlines():
            s, pid = map(int, line.split())
            runs.setdefault(s, []).append(pid)
    return runs


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(") ")[-1][0] != "Z"
    except OSError:
        return False


SWEEP_SECONDS = 5
"""Seconds each trial of the interrupted sweep sleeps (6 trials on 2 workers: 15 s)."""


def _record_files(run: Path) -> list[Path]:
    """The trial records (not the hidden temporaries of a write in progress)."""
    folder = run / "trials"
    return [p for p in folder.glob("*.json") if not p.name.startswith(".")] if (
        folder.is_dir()) else []


def _records(run: Path) -> set[int]:
    return {json.loads(p.read_text())["trial"]["seed"] for p in _record_files(run)}


def _interrupt_runner(sig):
    """Start a sweep, interrupt it once a trial has finished and others run, then resume it.

    The resume is the same command (a different config would be other trials); it must
    run each trial that has no record exactly once and none of the others.
    """

    def runner(case, sb, argv):
        ledger = sb.root / "ledger"
        args = ["sweep", "sleepy", "--seeds", 6, "--workers", 2, "--out", sb.run,
                "--no-progress", "--no-report", "--set", f"ledger={ledger}",
                "--set", f"seconds={SWEEP_SECONDS}"]
        # Ctrl-C as at a terminal: SIGINT at its default even if this benchmark runs as a
        # background job of a shell without job control (an ignored SIGINT is inherited)
        proc = subprocess.Popen([*_sporadic(), *map(str, args)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                env=_env(), start_new_session=True,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        deadline = time.monotonic() + TIMEOUT
        while not (_record_files(sb.run) and len(_ledger(ledger)) >= 3
                   ) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.1)
        workers = {p for ps in _ledger(ledger).values() for p in ps}
        t0 = time.monotonic()
        os.killpg(proc.pid, sig) if sig == signal.SIGINT else os.kill(proc.pid, sig)
        out, err = proc.communicate(timeout=60)
        quick = time.monotonic() - t0 < 15
        time.sleep(2 * 0.25 + 1.0)
        orphans = [p for p in workers if _alive(p)]
        for p in orphans:
            os.kill(p, signal.SIGKILL)
        before = {s: len(p) for s, p in _ledger(ledger).items()}
        done = _records(sb.run)
        resumed = _run(args)
        after = _ledger(ledger)
        once = all(len(after.get(s, [])) - before.get(s, 0) == (0 if s in done else 1)
                   for s in range(6)) and _records(sb.run) == set(range(6))
        case.result = dict(quick=quick, orphans=orphans, once=once, resumed=resumed.returncode,
                           rc=proc.returncode, done=sorted(done),
                           stderr=err.strip().splitlines()[-3:],
                           resumed_stderr=resumed.stderr.strip().splitlines()[-1:])
        expected = 130 if sig == signal.SIGINT else -signal.SIGKILL
        ok = (quick and not orphans and once and resumed.returncode == 0
              and proc.returncode == expected and 0 < len(done) < 6)
        lines = [ln for ln in err.splitlines() if ln.strip()]
        if sig == signal.SIGINT and not (len(lines) == 1 and "interrupted" in lines[0]):
            ok = False
        return subprocess.CompletedProcess(args, 0 if ok else 1, out, err)

    return runner


def _sweep_cases() -> list[Case]:
    return [
        Case("sweep", "Ctrl-C mid-way, then resume", lambda sb: [], expect=0,
             check=lambda sb, p: True, runner=_interrupt_runner(signal.SIGINT)),
        Case("sweep", "driver SIGKILLed mid-way, then resume", lambda sb: [], expect=0,
             check=lambda sb, p: True, runner=_interrupt_runner(signal.SIGKILL)),
    ]


_WORLD = [
    ("ball outside the field", "w.reset(seed=0, ball_positions=[(6.0, 0.0)])"),
    ("ball below the floor", "w.reset(seed=0, ball_positions=[(-3.0, 0.0, 0.0)])"),
    ("ball inside the platform", "w.reset(seed=0, ball_positions=[(3.0, 3.0)])"),
    ("ball half sunk in the platform", "w.reset(seed=0, ball_positions=[(3.0, 3.0, 0.3)])"),
    ("robot outside the field", "w.reset(seed=0, robot_poses=[(5.5, 0.0, 0.0)])"),
    ("robot inside the platform", "w.reset(seed=0, robot_poses=[(3.0, 3.0, 0.0)])"),
    ("field_size NaN", "WorldConfig(field_size=float('nan'))"),
    ("timestep NaN", "WorldConfig(timestep=float('nan'))"),
    ("platform_center NaN", "WorldConfig(platform_center=(float('nan'), 0.0))"),
    ("viterbi given probabilities", "viterbi(np.array([0.6, 0.4]), np.log([[0.7, 0.3], "
                                    "[0.4, 0.6]]), np.zeros((3, 2)))"),
]


def _world_cases() -> list[Case]:
    prelude = ("import numpy as np\nfrom sporadic.world import World, WorldConfig\n"
               "from sporadic.imitation import viterbi\nw = World(WorldConfig())\n")

    def runner(case, sb, argv):
        code = prelude + ("try:\n    " + case.stmt + "\nexcept ValueError as e:\n"
                          "    import sys; print(e, file=sys.stderr); sys.exit(2)\n")
        return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              timeout=TIMEOUT, env=_env())

    cases = []
    for name, stmt in _WORLD:
        c = Case("world", name, lambda sb: [], runner=runner)
        c.stmt = stmt
        cases.append(c)
    return cases


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only", default=None, help="one class: config, ownership, integrity, "
                    "links, sweep, world")
    ap.add_argument("--match", default=None, help="only the cases whose name holds this text")
    ap.add_argument("--out", type=Path, default=None, help="write the per-case table (JSON)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bad-inputs-") as tmp:
        tmp = Path(tmp)
        cache = tmp / "_cache"
        cache.mkdir()
        cases = (_config_cases() + _ownership_cases() + _integrity_cases(cache)
                 + _links_cases() + _sweep_cases() + _world_cases())
        if args.only:
            cases = [c for c in cases if c.cls == args.only]
        if args.match:
            cases = [c for c in cases if args.match in c.name]
        if any(c.cls == "integrity" for c in cases):
            _explore_run(cache)

        def one(k):
            work = tmp / f"case{k}"
            work.mkdir()
            try:
                return classify(cases[k], work)
            except Exception as err:  # noqa: BLE001 - a broken case is counted, not hidden
                return "silent_wrong", f"case setup failed: {err!r}"

        rows = []
        with ThreadPoolExecutor(args.jobs) as pool:  # each row printed as its case ends
            for case, (outcome, detail) in zip(cases, pool.map(one, range(len(cases))),
                                               strict=True):
                rows.append({"class": case.cls, "case": case.name, "outcome": outcome,
                             "detail": detail})
                print(f"{case.cls:<10} {outcome:<12} {case.name:<48} {detail}", flush=True)
    by_class: dict[str, dict[str, int]] = {}
    for r in rows:
        by_class.setdefault(r["class"], {}).setdefault(r["outcome"], 0)
        by_class[r["class"]][r["outcome"]] += 1
    for cls, counts in by_class.items():
        print(f"# {cls}: {sum(counts.values())} cases, {counts}")
    if args.out:
        args.out.write_text(json.dumps(rows, indent=1) + "\n")
    total = {k: sum(r["outcome"] == k for r in rows)
             for k in ("clear_error", "traceback", "silent_wrong", "data_loss", "escaped")}
    print(f"cases={len(rows)} " + " ".join(f"{k}={v}" for k, v in total.items()))


if __name__ == "__main__":
    main()
