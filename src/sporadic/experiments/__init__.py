"""experiments layer: configs, run directories, sweeps and the registry of experiments.

Public names are loaded lazily from their modules on first use, so importing the package
is cheap and a broken sibling module does not break the others.

- :mod:`~sporadic.experiments.config`: ``resolve_config``, ``from_dict``, ``to_dict``,
  ``to_toml``, ``with_overrides``, ``describe``, ``ConfigError``.
- :mod:`~sporadic.experiments.rundir`: ``RunDir`` and the ``atomic_*`` writers.
- :mod:`~sporadic.experiments.sweep`: ``Trial``, ``make_trials``, ``run_sweep``,
  ``SweepResult``, ``SweepError``, ``summarize``.
- :mod:`~sporadic.experiments.registry`: ``register``, ``Experiment``,
  ``run_experiment``, ``sweep_experiment``.
"""

import importlib
from typing import Any

_EXPORTS = {
    "sporadic.experiments.config": (
        "ConfigError",
        "FieldInfo",
        "describe",
        "field_help",
        "from_dict",
        "load_toml",
        "parse_override",
        "resolve_config",
        "to_dict",
        "to_toml",
        "with_overrides",
    ),
    "sporadic.experiments.rundir": (
        "RunDir",
        "atomic_open",
        "atomic_path",
        "atomic_write_bytes",
        "atomic_write_json",
        "atomic_write_text",
        "json_ready",
    ),
    "sporadic.experiments.sweep": (
        "BACKENDS",
        "SweepError",
        "SweepResult",
        "Trial",
        "load_records",
        "make_trials",
        "run_sweep",
        "summarize",
    ),
    "sporadic.experiments.registry": (
        "Experiment",
        "register",
        "run_experiment",
        "sweep_experiment",
    ),
}
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'sporadic.experiments' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
