"""experiments layer: configs, run directories, sweeps and the registry of experiments.

Public names are loaded lazily from their modules on first use, so importing the package
is cheap and a broken sibling module does not break the others. Each module's
``__all__`` (its first, literal assignment) is the one list of its public names: the
package reads it from the module's source, without importing the module.

- :mod:`~sporadic.experiments.config`: ``resolve_config``, ``from_dict``, ``to_dict``,
  ``to_toml``, ``with_overrides``, ``describe``, ``ConfigError``.
- :mod:`~sporadic.experiments.rundir`: ``RunDir``; :mod:`~sporadic.experiments.atomic`:
  the ``atomic_*`` writers; :mod:`~sporadic.experiments.integrity`: the checks of another
  run's output (``finished_input``, ``load_checked``).
- :mod:`~sporadic.experiments.sweep`: ``Trial``, ``make_trials``, ``run_sweep``,
  ``SweepResult``, ``SweepError``, ``summarize``.
- :mod:`~sporadic.experiments.registry`: ``register``, ``Experiment``,
  ``run_experiment``, ``sweep_experiment``.
"""

import ast
import functools
import importlib
import importlib.util
from pathlib import Path
from typing import Any

_MODULES = ("config", "rundir", "atomic", "integrity", "sweep", "registry")


def _declared(module: str) -> list[str]:
    """The ``__all__`` of ``sporadic.experiments.<module>``, read from its source."""
    spec = importlib.util.find_spec(f"{__name__}.{module}")
    if spec is None or spec.origin is None:
        return []
    tree = ast.parse(Path(spec.origin).read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets
        ):
            return list(ast.literal_eval(node.value))
    return []


@functools.cache
def _where() -> dict[str, str]:
    out: dict[str, str] = {}
    for module in _MODULES:
        for name in _declared(module):
            out.setdefault(name, f"{__name__}.{module}")
    return out


def __getattr__(name: str) -> Any:
    if name == "__all__":
        return sorted(_where())
    module = _where().get(name)
    if module is None:
        raise AttributeError(f"module 'sporadic.experiments' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_where()))
