"""Every config of every registered experiment refuses a wrong value at construction.

The class: counts below their minimum, non-finite budgets (an infinite life never ends, a
NaN compares false everywhere), probabilities outside [0, 1], even windows, video sizes the
encoder refuses, absurd seed ranges. Each is ONE line naming the field, what came and what
is allowed, exit code 2, before any work: no run directory is created and nothing outside
it changes.
"""

import dataclasses
import math
import re
import typing

import pytest

from sporadic.experiments import registry
from sporadic.experiments.config import (
    ConfigError,
    _fields,
    describe,
    example_override,
    resolve_config,
)
from sporadic.experiments.limits import limit_of

registry.load_experiment_modules()
PACKAGE_EXPERIMENTS = [e for e in registry.experiments()
                       if e.fn.__module__.startswith("sporadic.")]


def _numeric(tp) -> bool:
    if tp in (int, float):
        return True
    args = typing.get_args(tp)
    return typing.get_origin(tp) is tuple and bool(args) and all(
        a in (int, float) or a is Ellipsis for a in args)


def _leaves():
    for exp in PACKAGE_EXPERIMENTS:
        for name, (_f, tp) in _fields(exp.config_cls).items():
            if _numeric(tp):
                yield exp, name, tp


def _outside(limit, tp):
    """Values just outside ``limit`` (and the non-finite ones every float refuses)."""
    is_int = tp is int or int in typing.get_args(tp)
    bad = [] if is_int else [math.nan, math.inf, -math.inf]
    if limit.low is not None:
        bad.append(limit.low if limit.low_open else limit.low - 1)
    if limit.high is not None:
        bad.append(limit.high if limit.high_open else limit.high + 1)
    if limit.parity is not None:
        ok = int(limit.low or 0) + 2
        bad.append(ok + (1 if ok % 2 == limit.parity else 0))
    return bad


def test_the_registry_holds_every_stage():
    names = {e.name for e in PACKAGE_EXPERIMENTS}
    assert {"explore", "learn-skills", "learn-strategy", "observe", "recognize", "guided",
            "demo"} <= names


@pytest.mark.parametrize(("exp", "name", "tp"), list(_leaves()),
                         ids=lambda v: getattr(v, "name", None) or str(v))
def test_every_numeric_field_declares_its_limits_and_refuses_what_is_outside(exp, name, tp):
    limit = limit_of(exp.config_cls, name)
    assert limit is not None, f"{exp.config_cls.__name__}.{name} declares no limit in LIMITS"
    default = getattr(exp.default_config(), name)
    for value in _outside(limit, tp):
        if typing.get_origin(tp) is tuple:
            # as many values as the default holds (one for an empty default, e.g. eval_at=())
            value = (value,) * max(1, len(default)) if isinstance(default, tuple) else (value,)
        text = ",".join(map(repr, value)) if isinstance(value, tuple) else repr(value)
        with pytest.raises(ConfigError) as info:
            resolve_config(exp.config_cls, overrides=[f"{name}={text}"])
        message = str(info.value)
        assert "\n" not in message and name in message, message
        # and the Python API refuses it the same way, at construction
        with pytest.raises(ConfigError, match=name):
            dataclasses.replace(exp.default_config(), **{name: value})


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["explore", "--set", "n_traces=0"], ["n_traces", "an int >= 1", "got 0"]),
        (["learn-strategy", "--set", "life_seconds=inf"], ["life_seconds", "> 0", "inf"]),
        (["learn-strategy", "--set", "life_seconds=nan"], ["life_seconds", "nan"]),
        (["guided", "--set", "budget=-5"], ["budget", "> 0", "-5"]),
        (["guided", "--set", "success_goal=1.5"], ["success_goal", "[0, 1]", "1.5"]),
        (["recognize", "--set", "vote_window=4"], ["vote_window", "odd", "got 4"]),
        (["recognize", "--set", "theta=-0.1"], ["theta", "[0, 1]"]),
        (["observe", "--set", "ball_distance=4,1"], ["ball_distance", "low <= high"]),
        (["demo", "--set", "video_width=481"], ["video_width", "even", "481"]),
        (["demo", "--set", "video_height=100000"], ["video_height", "4096"]),
        (["learn-skills", "--set", "seed=-1"], ["seed", ">= 0", "-1"]),
        (["sweep", "sleepy", "--seeds", "0-100000000000"], ["--seeds", "at most"]),
        (["sweep", "sleepy", "--seeds", "100000000000"], ["--seeds", "at most"]),
    ],
    ids=lambda v: " ".join(v) if isinstance(v, list) and v and v[0] != "n" else None,
)
def test_bad_value_is_one_line_exit_2_and_no_work(main, sandbox, one_line, args, needles):
    sandbox.freeze()
    code, err = main(*args[:1], *args[1:2] if args[0] == "sweep" else (), "--out", sandbox.run,
                     *(args[2:] if args[0] == "sweep" else args[1:]))
    assert code == 2
    one_line(err, *needles)
    assert not sandbox.run.exists()
    assert sandbox.unchanged()


def test_a_toml_file_is_held_to_the_same_limits(main, sandbox, one_line):
    bad = sandbox.root / "bad.toml"
    bad.write_text("life_seconds = inf\n")
    sandbox.freeze()
    code, err = main("learn-strategy", "--out", sandbox.run, "--config", bad)
    assert code == 2
    one_line(err, str(bad), "life_seconds", "inf")
    assert not sandbox.run.exists() and sandbox.unchanged()


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["guided", "--set", "budget=-5"], ["budget", "> 0"]),
        (["sweep", "sleepy", "--seeds", "0-100000000000"], ["--seeds", "at most 100000"]),
    ],
)
def test_the_real_command_refuses_before_any_work(cli, sandbox, one_line, args, needles):
    sandbox.freeze()
    proc = cli(*args, "--out", sandbox.run)
    assert proc.returncode == 2, proc.stderr
    one_line(proc.stderr, *needles)
    assert proc.stdout == ""
    assert not sandbox.run.exists() and sandbox.unchanged()


@pytest.mark.parametrize("exp", PACKAGE_EXPERIMENTS, ids=lambda e: e.name)
def test_the_example_a_malformed_set_names_is_a_field_of_that_command(main, sandbox, one_line,
                                                                      exp):
    from sporadic import cli as cli_module

    sandbox.freeze()
    code, err = main(exp.name, "--out", sandbox.run, "--set", "no-equals-sign")
    assert code == 2
    line = one_line(err, "expected KEY=VALUE", "'no-equals-sign'")
    example = re.search(r"\(e\.g\. (\S+)\)", line).group(1)
    assert example == example_override(exp.config_cls) != "KEY=VALUE"
    key = example.split("=", 1)[0]
    assert key in {f.key for f in describe(exp.config_cls)}
    resolve_config(exp.config_cls, overrides=[example])  # parses, builds, within the limits
    assert f"--set {example} " in cli_module._set_opt(exp.config_cls).help  # --help says it too
    assert not sandbox.run.exists() and sandbox.unchanged()
