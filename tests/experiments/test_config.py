import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sporadic.experiments.config import (
    ConfigError,
    describe,
    field_help,
    from_dict,
    parse_override,
    resolve_config,
    to_dict,
    to_toml,
    with_overrides,
)


@dataclass(frozen=True)
class Optim:
    lr: float = 0.01
    """Learning rate."""
    betas: tuple[float, float] = (0.9, 0.999)
    """Adam's two decay rates."""


@dataclass(frozen=True)
class Train:
    epochs: int = field(default=3, metadata={"help": "Passes over the data."})
    schedule: Literal["constant", "cosine"] = "constant"
    """Learning-rate schedule."""
    optim: Optim = field(default_factory=Optim)
    """The optimiser."""


@dataclass(frozen=True)
class Exp:
    seed: int = 0
    """Seed of the run."""
    name: str = "run"
    """Run name."""
    verbose: bool = False
    out: Path = Path("runs/x")
    sizes: tuple[int, ...] = (1, 2)
    budget: float | None = None
    """Time budget in seconds (none: unlimited)."""
    weights: dict[str, float] = field(default_factory=dict)
    train: Train = field(default_factory=lambda: Train(epochs=5))

    def __post_init__(self):
        if self.seed < 0:
            raise ValueError(f"seed must be >= 0, got {self.seed}")


@dataclass(frozen=True)
class NeedsValue:
    steps: int
    """No default."""


@dataclass(frozen=True)
class BadType:
    things: set[int] = field(default_factory=set)


def test_defaults_resolve_to_the_class_defaults():
    assert resolve_config(Exp) == Exp()
    # A section's default_factory instance is the base, not the section class's defaults.
    assert resolve_config(Exp).train.epochs == 5


@pytest.mark.parametrize(
    ("text", "attr", "expected"),
    [
        ("seed=7", ("seed",), 7),
        ("name=hello world", ("name",), "hello world"),
        ("name=", ("name",), ""),
        ("verbose=yes", ("verbose",), True),
        ("verbose=OFF", ("verbose",), False),
        ("out=/tmp/x", ("out",), Path("/tmp/x")),
        ("sizes=3, 4,5", ("sizes",), (3, 4, 5)),
        ("sizes=[6]", ("sizes",), (6,)),
        ("sizes=", ("sizes",), ()),
        ("budget=none", ("budget",), None),
        ("budget=2.5", ("budget",), 2.5),
        ("weights={a = 1, b = 0.5}", ("weights",), {"a": 1.0, "b": 0.5}),
        ("train.epochs=9", ("train", "epochs"), 9),
        ("train.schedule=cosine", ("train", "schedule"), "cosine"),
        ("train.optim.lr=1e-3", ("train", "optim", "lr"), 1e-3),
        ("train.optim.lr=2", ("train", "optim", "lr"), 2.0),
        ("train.optim.betas=0.5,0.6", ("train", "optim", "betas"), (0.5, 0.6)),
    ],
)
def test_override_parses_text_by_the_field_type(text, attr, expected):
    cfg = resolve_config(Exp, overrides=[text])
    value = cfg
    for a in attr:
        value = getattr(value, a)
    assert value == expected
    assert type(value) is type(expected)


def test_overrides_leave_the_other_fields_alone_and_later_ones_win():
    cfg = resolve_config(Exp, overrides=["train.optim.lr=0.5", "seed=1", "seed=2"])
    assert cfg == Exp(seed=2, train=Train(epochs=5, optim=Optim(lr=0.5)))


def test_toml_then_overrides_layering(tmp_path):
    path = tmp_path / "exp.toml"
    path.write_text(
        'name = "from-toml"\nsizes = [7, 8]\n\n[train]\nschedule = "cosine"\n\n'
        "[train.optim]\nlr = 0.2\n"
    )
    cfg = resolve_config(Exp, toml_path=path, overrides=["train.optim.lr=0.3"])
    assert cfg.name == "from-toml"
    assert cfg.sizes == (7, 8)
    assert cfg.train.schedule == "cosine"
    assert cfg.train.optim.lr == 0.3  # the command line wins over the file
    assert cfg.train.epochs == 5  # kept from the section's default_factory
    assert cfg.train.optim.betas == (0.9, 0.999)


def test_mapping_overrides_are_type_checked():
    assert resolve_config(Exp, overrides={"train.epochs": 4}).train.epochs == 4
    with pytest.raises(ConfigError, match=r"train\.epochs expects an int, got 'x' \(str\)"):
        resolve_config(Exp, overrides={"train.epochs": "x"})


def _error(fn, *args, **kwargs):
    with pytest.raises(ConfigError) as info:
        fn(*args, **kwargs)
    msg = str(info.value)
    assert "\n" not in msg
    return msg


@pytest.mark.parametrize(
    ("override", "needles"),
    [
        ("train.epochs=many", ["--set train.epochs=many", "train.epochs", "an int", "'many'"]),
        ("train.epochs=1.5", ["train.epochs", "an int", "'1.5'"]),
        ("verbose=maybe", ["verbose", "bool", "'maybe'"]),
        ("train.optim.lr=fast", ["train.optim.lr", "a float", "'fast'"]),
        ("train.schedule=linear", ["train.schedule", "one of 'constant', 'cosine'", "'linear'"]),
        ("train.optim.betas=0.1", ["train.optim.betas", "2 items", "'0.1'"]),
        ("sizes=1,x", ["sizes[1]", "an int", "'x'"]),
        ("budget=soon", ["budget", "a float or none", "'soon'"]),
        ("weights=a", ["weights", "TOML inline table"]),
        ("train.epoch=3", ["unknown config field 'train.epoch'", "did you mean 'train.epochs'"]),
        ("nmae=x", ["unknown config field 'nmae'", "did you mean 'name'"]),
        ("train=3", ["train is a section", "--set train.epochs=..."]),
        ("seed.x=3", ["seed is a value, not a section"]),
        ("seed", ["expected KEY=VALUE", "'seed'"]),
        ("seed=-1", ["invalid Exp", "seed must be >= 0"]),
    ],
)
def test_bad_override_gives_one_line_naming_field_expected_and_got(override, needles):
    msg = _error(resolve_config, Exp, overrides=[override])
    for needle in needles:
        assert needle in msg, (needle, msg)


def test_bad_toml_value_names_the_file_and_field(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('[train]\nepochs = "three"\n')
    msg = _error(resolve_config, Exp, toml_path=path)
    assert msg.startswith(str(path))
    assert "train.epochs expects an int, got 'three' (str)" in msg


def test_unknown_toml_section_key_is_reported(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[train.optim]\nlrr = 1.0\n")
    msg = _error(resolve_config, Exp, toml_path=path)
    assert "unknown config field 'train.optim.lrr'" in msg
    assert "did you mean 'train.optim.lr'" in msg


def test_toml_syntax_error_and_missing_file_are_one_line(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("name = \n")
    assert "not valid TOML" in _error(resolve_config, Exp, toml_path=path)
    assert "does not exist" in _error(resolve_config, Exp, toml_path=tmp_path / "none.toml")


def test_toml_scalar_where_a_section_belongs(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("train = 3\n")
    assert "train is a section" in _error(resolve_config, Exp, toml_path=path)


def test_field_without_default_must_be_set():
    assert "steps has no default" in _error(resolve_config, NeedsValue)
    assert resolve_config(NeedsValue, overrides=["steps=4"]) == NeedsValue(4)


def test_unsupported_field_type_is_a_type_error_naming_the_field():
    with pytest.raises(TypeError, match="things"):
        resolve_config(BadType, overrides=["things=1"])


def test_not_a_config_class():
    with pytest.raises(TypeError, match="dataclass"):
        resolve_config(dict)


def test_to_dict_from_dict_round_trip_and_json():
    cfg = Exp(
        seed=3,
        sizes=(4,),
        budget=1.5,
        weights={"w": 2.0},
        out=Path("a/b"),
        train=Train(epochs=1, schedule="cosine", optim=Optim(lr=0.1, betas=(0.1, 0.2))),
    )
    plain = to_dict(cfg)
    assert plain["train"]["optim"]["betas"] == [0.1, 0.2]
    assert plain["out"] == "a/b"
    assert from_dict(Exp, json.loads(json.dumps(plain))) == cfg


def test_from_dict_fills_missing_fields_with_defaults_and_rejects_unknown_ones():
    assert from_dict(Exp, {"train": {"optim": {"lr": 1.0}}}) == Exp(
        train=Train(epochs=5, optim=Optim(lr=1.0))
    )
    assert "unknown config field 'colour'" in _error(from_dict, Exp, {"colour": 1})


def test_with_overrides_returns_a_checked_copy():
    base = Exp()
    new = with_overrides(base, {"train.schedule": "cosine", "seed": 4})
    assert (new.seed, new.train.schedule, base.seed) == (4, "cosine", 0)
    assert with_overrides(base, ["sizes=9"]).sizes == (9,)
    assert "one of" in _error(with_overrides, base, {"train.schedule": "other"})


def test_parse_override_returns_key_and_typed_value():
    assert parse_override(Exp, "train.optim.betas=[0.1, 0.2]") == ("train.optim.betas", (0.1, 0.2))


def test_help_comes_from_metadata_or_attribute_docstring():
    assert field_help(Train, "epochs") == "Passes over the data."
    assert field_help(Optim, "lr") == "Learning rate."
    assert field_help(Exp, "verbose") == ""
    rows = {f.key: f for f in describe(Exp)}
    assert list(rows)[:3] == ["seed", "name", "verbose"]
    assert rows["train.epochs"].default == 5  # the section factory's value
    assert rows["train.optim.betas"].help == "Adam's two decay rates."
    assert rows["budget"].type == "a float or none"


def test_to_toml_is_read_back_by_resolve_config(tmp_path):
    cfg = Exp(
        seed=2,
        name='quote " back\\slash\nnewline\ttab',
        sizes=(),
        budget=3.0,
        weights={"odd key": 1.0, "b": -2.0},
        train=Train(optim=Optim(lr=1e-7, betas=(1e300, -0.0))),
    )
    path = tmp_path / "c.toml"
    path.write_text(to_toml(cfg))
    assert resolve_config(Exp, toml_path=path) == cfg


def test_none_is_a_comment_in_toml_but_kept_in_json(tmp_path):
    cfg = Exp(budget=None)
    text = to_toml(cfg)
    assert "# budget = none" in text
    assert "budget" not in tomllib.loads(text)
    assert from_dict(Exp, json.loads(json.dumps(to_dict(cfg)))).budget is None


@settings(max_examples=60, deadline=None)
@given(
    name=st.text(),
    seed=st.integers(min_value=0, max_value=2**62),
    lr=st.floats(allow_nan=False, allow_infinity=False),
    sizes=st.lists(st.integers(min_value=-(2**62), max_value=2**62), max_size=4),
    weights=st.dictionaries(
        st.text(max_size=5), st.floats(allow_nan=False, allow_infinity=False), max_size=3
    ),
)
def test_toml_round_trip_property(name, seed, lr, sizes, weights):
    cfg = Exp(
        seed=seed, name=name, sizes=tuple(sizes), weights=weights, train=Train(optim=Optim(lr=lr))
    )
    assert from_dict(Exp, tomllib.loads(to_toml(cfg))) == cfg
