r"""Experiment configuration: frozen dataclasses, TOML files and ``--set`` overrides.

An experiment's configuration is a frozen dataclass (CleanRL's ``Args``) whose every field
has a default and a help text, either as ``field(metadata={"help": ...})`` or as a string
literal on the line after the field (an attribute docstring). Sections nest: a field whose
type is itself a config dataclass is a section, addressed with dotted keys
(``train.lr``).

Values are resolved in three layers, later ones winning::

    class defaults  <-  TOML file (``[train]\\nlr = 0.1``)  <-  ``--set train.lr=0.1``

Every value is checked against the field's type annotation. A bad key or value raises
:class:`ConfigError` whose message is ONE line naming the field, what was expected and
what came, so the CLI can print it as it is.

Supported field types: ``bool``, ``int``, ``float`` (an ``int`` is accepted), ``str``,
``pathlib.Path``, ``Literal[...]`` of strings/ints, ``tuple[T, ...]`` and fixed
``tuple[T1, T2]``, ``dict[str, T]``, ``X | None``, unions of these, ``typing.Any``
(any TOML value), and nested config dataclasses (sections).

On the command line a value is written as text and parsed by the field's type:
``true/false/yes/no/on/off/1/0`` for bools, ``none``/``null`` for an optional field left
unset, comma-separated items or a TOML array (``[1, 2]``) for tuples, a TOML inline table
(``{a = 1}``) for dicts; strings are taken verbatim.

Examples
--------
>>> from dataclasses import dataclass, field
>>> @dataclass(frozen=True)
... class Train:
...     lr: float = 0.01
...     '''Learning rate.'''
...     epochs: int = field(default=3, metadata={"help": "Passes over the data."})
>>> @dataclass(frozen=True)
... class Exp:
...     seed: int = 0
...     '''Seed of the run's generator.'''
...     train: Train = field(default_factory=Train)
...     '''Training section.'''
>>> resolve_config(Exp, overrides=["train.lr=0.5", "seed=3"])
Exp(seed=3, train=Train(lr=0.5, epochs=3))
>>> to_dict(Exp())
{'seed': 0, 'train': {'lr': 0.01, 'epochs': 3}}
>>> try:
...     resolve_config(Exp, overrides=["train.epochs=many"])
... except ConfigError as err:
...     print(err)
--set train.epochs=many: train.epochs expects an int, got 'many'
"""

import ast
import dataclasses
import difflib
import functools
import inspect
import math
import re
import textwrap
import tomllib
import types
import typing
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path, PurePath
from typing import Any, Literal, TypeVar

import tomli_w

from sporadic.experiments.limits import check_value, limit_of

__all__ = [
    "ConfigError",
    "FieldInfo",
    "describe",
    "example_override",
    "field_help",
    "from_dict",
    "load_toml",
    "parse_override",
    "resolve_config",
    "to_dict",
    "to_toml",
    "with_overrides",
]

C = TypeVar("C")

_TRUE = frozenset({"true", "yes", "on", "1"})
_FALSE = frozenset({"false", "no", "off", "0"})
_NONE = frozenset({"none", "null"})
_INT_RE = re.compile(r"[+-]?\d(?:_?\d)*")


class ConfigError(ValueError):
    """A configuration key or value is wrong; ``str(err)`` is one line fit to print.

    Attributes
    ----------
    key : str or None
        Dotted key of the field at fault (``"train.lr"``), if there is one.
    source : str
        Where the value came from: ``"--set train.lr=x"``, a TOML path, ``"dict"``, ...
    """

    def __init__(self, message: str, *, key: str | None = None, source: str = "") -> None:
        line = " ".join(message.split())
        super().__init__(f"{source}: {line}" if source else line)
        self.key = key
        self.source = source


# ----------------------------------------------------------------------------- fields


def _is_config(tp: Any) -> bool:
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def _check_config_class(cls: Any, what: str = "cls") -> None:
    if not _is_config(cls):
        raise TypeError(f"{what} must be a dataclass type (a config class), got {cls!r}")


@functools.cache
def _fields(cls: type) -> dict[str, tuple[dataclasses.Field[Any], Any]]:
    """Map field name -> (dataclass field, resolved type annotation) for an init field."""
    try:
        hints = typing.get_type_hints(cls)
    except NameError as err:
        raise TypeError(
            f"cannot resolve the field annotations of config class {cls.__qualname__}: {err}; "
            "define config classes (and their sections) at module level"
        ) from err
    return {f.name: (f, hints[f.name]) for f in dataclasses.fields(cls) if f.init}


@functools.cache
def _attribute_docstrings(cls: type) -> dict[str, str]:
    """String literals following a field in the class body (PEP 257 attribute docstrings)."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if not dataclasses.is_dataclass(klass):
            continue
        try:
            source = textwrap.dedent(inspect.getsource(klass))
        except (OSError, TypeError):
            continue
        try:
            tree = ast.parse(source)
        except SyntaxError:
            continue
        node = tree.body[0] if tree.body else None
        if not isinstance(node, ast.ClassDef):
            continue
        body = node.body
        for stmt, nxt in zip(body, body[1:], strict=False):
            if (
                isinstance(stmt, ast.AnnAssign)
                and isinstance(stmt.target, ast.Name)
                and isinstance(nxt, ast.Expr)
                and isinstance(nxt.value, ast.Constant)
                and isinstance(nxt.value.value, str)
            ):
                docs[stmt.target.id] = inspect.cleandoc(nxt.value.value)
    return docs


def field_help(cls: type, name: str) -> str:
    """Help text of field ``name`` of config class ``cls`` ("" when it has none).

    ``field(metadata={"help": ...})`` wins over an attribute docstring.
    """
    _check_config_class(cls)
    fields = _fields(cls)
    if name not in fields:
        raise ValueError(f"{cls.__name__} has no field {name!r}; fields: {', '.join(fields)}")
    meta_help = fields[name][0].metadata.get("help")
    if meta_help is not None:
        return " ".join(str(meta_help).split())
    return " ".join(_attribute_docstrings(cls).get(name, "").split())


def _has_default(f: dataclasses.Field[Any]) -> bool:
    return f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING


def _default(f: dataclasses.Field[Any]) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    return f.default_factory()  # type: ignore[misc]


# ----------------------------------------------------------------------------- type names


def _type_name(tp: Any) -> str:
    if tp is Any:
        return "any value"
    if tp is bool:
        return "a bool (true/false)"
    if tp is int:
        return "an int"
    if tp is float:
        return "a float"
    if tp is str:
        return "a string"
    if isinstance(tp, type) and issubclass(tp, PurePath):
        return "a path"
    if _is_config(tp):
        return f"a [{tp.__name__}] section"
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in args)
    if origin in (typing.Union, types.UnionType):
        names = [_type_name(a) for a in args if a is not type(None)]
        if type(None) in args:
            names.append("none")
        return " or ".join(names)
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {_plural(args[0])}"
        return f"a list of {len(args)} items ({', '.join(_type_name(a) for a in args)})"
    if origin is dict:
        return f"a table of {_plural(args[1]) if len(args) == 2 else 'values'}"
    return getattr(tp, "__name__", repr(tp))


def _plural(tp: Any) -> str:
    name = _type_name(tp)
    for article in ("an ", "a "):
        if name.startswith(article):
            return name[len(article) :] + "s"
    return name


def _got(value: Any) -> str:
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{text} ({type(value).__name__})"


# ----------------------------------------------------------------------------- coercion


def _first_arm(arms: list[Any], attempt: Any, fail: Any) -> Any:
    """``attempt(arm)`` of the first arm of a union that takes the value, else ``fail()``."""
    for arm in arms:
        try:
            return attempt(arm)
        except ConfigError:
            continue
    return fail()


def _coerce(value: Any, tp: Any, key: str, source: str) -> Any:
    """Check a typed value (from TOML, JSON or Python) against ``tp``; return it converted."""

    def fail() -> typing.NoReturn:
        raise ConfigError(
            f"{key} expects {_type_name(tp)}, got {_got(value)}", key=key, source=source
        )

    if tp is Any:
        return value
    if tp is bool:
        if isinstance(value, bool):
            return value
        fail()
    if tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        fail()
    if tp is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            if not math.isfinite(value):
                raise ConfigError(
                    f"{key} must be a finite number, got {value!r}", key=key, source=source
                )
            return float(value)
        fail()
    if tp is str:
        if isinstance(value, str):
            return value
        fail()
    if isinstance(tp, type) and issubclass(tp, PurePath):
        if isinstance(value, (str, PurePath)):
            return tp(value)
        fail()
    if _is_config(tp):
        if isinstance(value, tp):
            return value
        if isinstance(value, Mapping):
            return _build(tp, value, key + ".", source)
        fail()
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin is Literal:
        for choice in args:
            if type(value) is type(choice) and value == choice:
                return value
        fail()
    if origin in (typing.Union, types.UnionType):
        if value is None:
            if type(None) in args:
                return None
            fail()
        arms = [a for a in args if a is not type(None)]
        return _first_arm(arms, lambda arm: _coerce(value, arm, key, source), fail)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            fail()
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], f"{key}[{i}]", source) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(
                f"{key} expects {_type_name(tp)}, got {len(value)} items {_got(value)}",
                key=key,
                source=source,
            )
        return tuple(
            _coerce(v, a, f"{key}[{i}]", source)
            for i, (v, a) in enumerate(zip(value, args, strict=True))
        )
    if origin is dict:
        if not isinstance(value, Mapping):
            fail()
        val_tp = args[1] if len(args) == 2 else Any
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise ConfigError(
                    f"{key} expects string keys, got key {_got(k)}", key=key, source=source
                )
            out[k] = _coerce(v, val_tp, f"{key}.{k}", source)
        return out
    raise TypeError(
        f"config field {key} has type {tp!r}, which configs do not support; use bool, int, "
        "float, str, Path, Literal, tuple, dict[str, T], X | None or a nested dataclass"
    )


def _parse_toml_value(text: str) -> Any:
    return tomllib.loads(f"v = {text}")["v"]


def _parse_text(text: str, tp: Any, key: str, source: str) -> Any:
    """Parse command-line text ``text`` as a value of type ``tp``."""
    stripped = text.strip()
    low = stripped.lower()

    def fail(detail: str = "") -> typing.NoReturn:
        raise ConfigError(
            f"{key} expects {_type_name(tp)}, got {text!r}{detail}", key=key, source=source
        )

    if tp is Any:
        try:
            return _parse_toml_value(stripped)
        except tomllib.TOMLDecodeError:
            return text
    if tp is str:
        return text
    if tp is bool:
        if low in _TRUE:
            return True
        if low in _FALSE:
            return False
        fail()
    if tp is int:
        if _INT_RE.fullmatch(stripped):
            return int(stripped)
        fail()
    if tp is float:
        try:
            return float(stripped)
        except ValueError:
            fail()
    if isinstance(tp, type) and issubclass(tp, PurePath):
        return tp(text)
    if _is_config(tp):
        names = list(_fields(tp))
        example = f"{key}.{names[0]}=..." if names else f"{key}.FIELD=..."
        raise ConfigError(
            f"{key} is a section, not a value; set one of its fields, e.g. --set {example}",
            key=key,
            source=source,
        )
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin is Literal:
        for choice in args:
            if str(choice) == stripped:
                return choice
        fail()
    if origin in (typing.Union, types.UnionType):
        if low in _NONE and type(None) in args:
            return None
        arms = [a for a in args if a is not type(None)]
        # A str arm would swallow any text, so try the others first.
        arms.sort(key=lambda a: a is str)
        return _first_arm(arms, lambda arm: _parse_text(text, arm, key, source), fail)
    if origin is tuple:
        if stripped.startswith("["):
            try:
                items = _parse_toml_value(stripped)
            except tomllib.TOMLDecodeError as err:
                fail(f" (not a TOML array: {err})")
            return _coerce(items, tp, key, source)
        parts = [] if stripped == "" else [p.strip() for p in stripped.split(",")]
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(
                _parse_text(p, args[0], f"{key}[{i}]", source) for i, p in enumerate(parts)
            )
        if len(parts) != len(args):
            fail(f" ({len(parts)} items)")
        return tuple(
            _parse_text(p, a, f"{key}[{i}]", source)
            for i, (p, a) in enumerate(zip(parts, args, strict=True))
        )
    if origin is dict:
        try:
            table = _parse_toml_value(stripped)
        except tomllib.TOMLDecodeError:
            fail(" (write a TOML inline table such as {a = 1, b = 2})")
        return _coerce(table, tp, key, source)
    return _coerce(text, tp, key, source)


# ----------------------------------------------------------------------------- building


def _unknown_key(cls: type, prefix: str, name: str, source: str) -> ConfigError:
    fields = list(_fields(cls))
    full = prefix + name
    close = difflib.get_close_matches(name, fields, n=1)
    hint = f"; did you mean '{prefix}{close[0]}'?" if close else ""
    where = f"fields of {prefix[:-1]}" if prefix else f"fields of {cls.__name__}"
    return ConfigError(
        f"unknown config field '{full}'{hint} ({where}: {', '.join(fields)})",
        key=full,
        source=source,
    )


def _build(cls: type[C], raw: Mapping[str, Any], prefix: str, source: str) -> C:
    fields = _fields(cls)
    for name in raw:
        if name not in fields:
            raise _unknown_key(cls, prefix, str(name), source)
    kwargs: dict[str, Any] = {}
    for name, (f, tp) in fields.items():
        key = prefix + name
        if name in raw:
            value = raw[name]
            if _is_config(tp) and isinstance(value, Mapping) and _has_default(f):
                value = _deep_merge(to_dict(_default(f)), value)
            kwargs[name] = _coerce(value, tp, key, source)
        elif _has_default(f):
            continue
        elif _is_config(tp):
            kwargs[name] = _build(tp, {}, key + ".", source)
        else:
            raise ConfigError(
                f"config field {key} has no default; set it, e.g. --set {key}=...",
                key=key,
                source=source,
            )
    try:
        return cls(**kwargs)
    except ConfigError as err:
        if err.source:
            raise
        # raised by the class's own checks (check_limits): name the field by its full key
        key = err.key
        message = str(err)
        if key is not None and prefix and message.startswith(key):
            message, key = prefix + message, prefix + key
        raise ConfigError(message, key=key, source=source) from None
    except (ValueError, TypeError) as err:
        raise ConfigError(f"invalid {cls.__name__}: {err}", source=source) from err


def _deep_merge(base: Mapping[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in top.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = v
    return out


def from_dict(cls: type[C], data: Mapping[str, Any], *, source: str = "dict") -> C:
    """Build config ``cls`` from a nested dict; missing fields take their defaults.

    Parameters
    ----------
    cls : dataclass type
        The config class.
    data : mapping
        Nested ``{field: value, section: {field: value}}``, as :func:`to_dict` makes or
        TOML/JSON loads. Tuples may come as lists and paths as strings.
    source : str
        Named in error messages (a file path, ``"--set"``, ...).

    Raises
    ------
    ConfigError
        For an unknown key, a value of the wrong type or a field without a default
        left unset; one line.
    """
    _check_config_class(cls)
    if not isinstance(data, Mapping):
        raise ConfigError(f"a config must be a table of fields, got {_got(data)}", source=source)
    return _build(cls, data, "", source)


def to_dict(config: Any) -> dict[str, Any]:
    """Nested plain dict of a config instance (JSON-ready: tuples become lists, paths str).

    ``from_dict(type(c), to_dict(c)) == c`` for every config ``c``.
    """
    if not (dataclasses.is_dataclass(config) and not isinstance(config, type)):
        raise TypeError(f"config must be a dataclass instance, got {_got(config)}")
    return {name: _plain(getattr(config, name)) for name in _fields(type(config))}


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return to_dict(value)
    if isinstance(value, PurePath):
        return str(value)
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    return value


# ----------------------------------------------------------------------------- overrides


def _checked(cls: type, key: str, value: Any, source: str) -> Any:
    """``value`` of dotted field ``key`` of ``cls``, checked against its declared limit."""
    *sections, name = key.split(".")
    owner = cls
    for part in sections:
        owner = _fields(owner)[part][1]
    why = check_value(value, limit_of(owner, name), _fields(owner)[name][1], key)
    if why is not None:
        raise ConfigError(why, key=key, source=source)
    return value


def _field_type(cls: type, key: str, source: str) -> Any:
    """Type of the field at dotted ``key`` inside ``cls`` (raises ConfigError if unknown)."""
    parts = key.split(".")
    current: type = cls
    prefix = ""
    for i, part in enumerate(parts):
        fields = _fields(current)
        if part not in fields:
            raise _unknown_key(current, prefix, part, source)
        tp = fields[part][1]
        if i == len(parts) - 1:
            return tp
        if not _is_config(tp):
            raise ConfigError(
                f"{prefix}{part} is a value, not a section, so '{key}' names nothing",
                key=key,
                source=source,
            )
        current = tp
        prefix += part + "."
    raise AssertionError("unreachable")


def parse_override(cls: type, text: str) -> tuple[str, Any]:
    """Parse one ``"section.field=value"`` string against config class ``cls``.

    Returns
    -------
    key : str
        The dotted key.
    value : object
        The value parsed by the field's type.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class Cfg:
    ...     sizes: tuple[int, ...] = (1,)
    >>> parse_override(Cfg, "sizes=4,8")
    ('sizes', (4, 8))
    """
    _check_config_class(cls)
    if not isinstance(text, str):
        raise TypeError(f"an override must be a 'KEY=VALUE' string, got {_got(text)}")
    source = f"--set {text}"
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ConfigError(
            f"expected KEY=VALUE (e.g. {example_override(cls)}), got {text!r}", source="--set"
        )
    tp = _field_type(cls, key, source)
    return key, _checked(cls, key, _parse_text(value, tp, key, source), source)


def example_override(cls: type) -> str:
    """A ``KEY=VALUE`` that ``--set`` accepts for ``cls``: preferably a budget, doubled.

    For help texts and error messages, so that the example is a real field of the command.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class Cfg:
    ...     seed: int = 0
    ...     n_traces: int = 100
    >>> example_override(Cfg)
    'n_traces=200'
    """
    fields = [f for f in describe(cls) if f.has_default and f.default is not None]
    numbers = [f for f in fields if isinstance(f.default, int | float)
               and not isinstance(f.default, bool) and "seed" not in f.key]
    budgets = [f for f in numbers if re.search(r"traces|seconds|budget|steps|episodes", f.key)]
    for pick in [*budgets, *numbers, *fields]:
        for value in ([pick.default * 2] if pick in numbers else []) + [pick.default]:
            if isinstance(value, bool):
                text = "true" if value else "false"
            elif isinstance(value, list) and all(isinstance(v, int | float | str) for v in value):
                text = ",".join(map(str, value))
            elif isinstance(value, int | float | str):
                text = str(value)
            else:
                continue
            example = f"{pick.key}={text}"
            try:
                parse_override(cls, example)
            except ConfigError:
                continue
            return example
    return "KEY=VALUE"


def _nest(key: str, value: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    node = out
    parts = key.split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
    node[parts[-1]] = value
    return out


def _check_raw(cls: type, raw: Mapping[str, Any], prefix: str, source: str) -> None:
    """Check keys and leaf types of a partial raw dict without building anything."""
    fields = _fields(cls)
    for name, value in raw.items():
        if name not in fields:
            raise _unknown_key(cls, prefix, str(name), source)
        tp = fields[name][1]
        key = prefix + name
        if _is_config(tp):
            if not isinstance(value, Mapping):
                raise ConfigError(
                    f"{key} is a section; expected a [{key}] table, got {_got(value)}",
                    key=key,
                    source=source,
                )
            _check_raw(tp, value, key + ".", source)
        else:
            why = check_value(_coerce(value, tp, key, source), limit_of(cls, name), tp, key)
            if why is not None:
                raise ConfigError(why, key=key, source=source)


def _raw_overrides(
    cls: type, overrides: Mapping[str, Any] | Iterable[str], source: str
) -> dict[str, Any]:
    raw: dict[str, Any] = {}
    if isinstance(overrides, str):
        raise TypeError(
            f"overrides must be a list of 'KEY=VALUE' strings or a mapping, got the string "
            f"{overrides!r}; wrap it in a list"
        )
    if isinstance(overrides, Mapping):
        for key, value in overrides.items():
            tp = _field_type(cls, key, source)
            value = _checked(cls, key, _coerce(value, tp, key, source), source)
            raw = _deep_merge(raw, _nest(key, value))
    else:
        for text in overrides:
            key, value = parse_override(cls, text)
            raw = _deep_merge(raw, _nest(key, value))
    return raw


def with_overrides(
    config: C, overrides: Mapping[str, Any] | Iterable[str], *, source: str = "override"
) -> C:
    """A copy of ``config`` with dotted-key overrides applied.

    Parameters
    ----------
    config : dataclass instance
        The config to copy.
    overrides : mapping or iterable of str
        ``{"train.lr": 0.1}`` with typed values, or ``["train.lr=0.1"]`` strings parsed as
        on the command line.
    source : str
        Named in error messages for mapping overrides.
    """
    cls = type(config)
    raw = _raw_overrides(cls, overrides, source)
    return _build(cls, _deep_merge(to_dict(config), raw), "", source)


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file; a missing file or a syntax error is a one-line ConfigError."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"config file {str(path)!r} does not exist") from None
    except IsADirectoryError:
        raise ConfigError(f"config file {str(path)!r} is a directory") from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"not valid TOML: {err}", source=str(path)) from None
    except UnicodeDecodeError as err:
        raise ConfigError(f"not UTF-8 text: {err}", source=str(path)) from None


def resolve_config(
    cls: type[C],
    toml_path: str | Path | None = None,
    overrides: Mapping[str, Any] | Iterable[str] = (),
) -> C:
    r"""The config of class ``cls``: defaults, then a TOML file, then overrides.

    Parameters
    ----------
    cls : dataclass type
        Frozen config dataclass, possibly with nested section dataclasses.
    toml_path : path, optional
        TOML file whose tables mirror the sections (``[train]\\nlr = 0.1``). It may set
        any subset of the fields. A ``config.toml`` saved by a run loads here.
    overrides : iterable of str or mapping
        ``"section.field=value"`` strings as given to ``--set`` (parsed by the field's
        type), or a mapping of dotted keys to typed values.

    Returns
    -------
    config : cls

    Raises
    ------
    ConfigError
        One line naming the field, what was expected and what came, and where from.
    """
    _check_config_class(cls)
    raw: dict[str, Any] = {}
    if toml_path is not None:
        source = str(toml_path)
        data = load_toml(toml_path)
        _check_raw(cls, data, "", source)
        raw = data
    raw = _deep_merge(raw, _raw_overrides(cls, overrides, "override"))
    return _build(cls, raw, "", "config")


# ----------------------------------------------------------------------------- describe


@dataclass(frozen=True)
class FieldInfo:
    """One leaf field of a config, for help listings."""

    key: str
    """Dotted key, e.g. ``train.lr``."""
    type: str
    """Human name of the expected type."""
    default: Any
    """Default value (plain, as in :func:`to_dict`), or ``None`` if it has none."""
    has_default: bool
    """Whether the field has a default."""
    help: str
    """Help text."""


def describe(cls: type) -> list[FieldInfo]:
    """Every leaf field of config class ``cls`` (sections flattened), in declaration order.

    Examples
    --------
    >>> from dataclasses import dataclass, field
    >>> @dataclass(frozen=True)
    ... class Cfg:
    ...     n: int = field(default=2, metadata={"help": "How many."})
    >>> describe(Cfg)
    [FieldInfo(key='n', type='an int', default=2, has_default=True, help='How many.')]
    """
    _check_config_class(cls)
    out: list[FieldInfo] = []
    _describe(cls, "", None, out)
    return out


def _describe(
    cls: type, prefix: str, defaults: dict[str, Any] | None, out: list[FieldInfo]
) -> None:
    for name, (f, tp) in _fields(cls).items():
        key = prefix + name
        if defaults is not None and name in defaults:
            has, default = True, defaults[name]
        elif _has_default(f):
            has, default = True, _plain(_default(f))
        else:
            has, default = False, None
        if _is_config(tp):
            _describe(tp, key + ".", default if has else None, out)
        else:
            limit = limit_of(cls, name)
            kind = _type_name(tp)
            if limit is not None:
                item = int if "int" in kind else float
                kind = f"{kind}: {limit.describe(item)}" if typing.get_origin(tp) else (
                    limit.describe(item) + (" or none" if "none" in kind else ""))
            out.append(FieldInfo(key, kind, default, has, field_help(cls, name)))


# ----------------------------------------------------------------------------- TOML output


def to_toml(config: Any) -> str:
    """TOML text of a config instance; :func:`resolve_config` reads it back.

    TOML has no null, so a field that is ``None`` is written as a comment and reads back
    as its default; the JSON copy a run saves (:meth:`RunDir.save_config`) keeps it.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class Run:
    ...     note: str | None = None
    ...     episodes: int = 4
    >>> print(to_toml(Run()))
    # note = none  (unset; TOML has no null)
    episodes = 4
    <BLANKLINE>
    """
    if not (dataclasses.is_dataclass(config) and not isinstance(config, type)):
        raise TypeError(f"config must be a dataclass instance, got {_got(config)}")
    unset: list[str] = []
    text = tomli_w.dumps(_without_none(to_dict(config), "", unset))
    head = "".join(f"# {key} = none  (unset; TOML has no null)\n" for key in unset)
    return head + text


def _without_none(table: Mapping[str, Any], prefix: str, unset: list[str]) -> dict[str, Any]:
    """``table`` without its None values (their dotted keys go to ``unset``)."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        if v is None:
            unset.append(prefix + k)
        elif isinstance(v, Mapping):
            out[k] = _without_none(v, f"{prefix}{k}.", unset)
        else:
            out[k] = v
    return out
