"""Episode recording: a per-step log of a world run, saved in a versioned file format.

Call :meth:`EpisodeRecorder.record` after each control step; :meth:`EpisodeRecorder.episode`
gives an :class:`Episode` of arrays, which :meth:`Episode.save` writes and
:meth:`Episode.load` reads.

File format ``sporadic-episode``, version 1
--------------------------------------------
One ``.npz`` file (``numpy.savez_compressed``, no pickles) holding

========================  ====================  ==========================================
key                       shape / dtype         meaning
========================  ====================  ==========================================
``header``                (n,) uint8            UTF-8 JSON, see below
``times``                 (T,) float64          simulated time after the step (s)
``robot_pose``            (T, R, 3) float64     x (m), y (m), yaw (rad) per robot
``actuators``             (T, R, 4) float64     measured I in ``ACTUATOR_NAMES`` order
``commands``              (T, R, 4) float64     commands as given to ``World.step``
``clipped``               (T, R) bool           whether the command was clipped to limits
``obs``                   (T, R, 6) float64     the paper's o in ``OBS_FIELDS`` order
``ball_in_view``          (T, R) bool           ``Observation.ball_in_view``
``charger``               (T, R, 2) float64     ``d_c`` (m), ``theta_c`` (rad)
``battery``               (T, R) float64        battery level in [0, 1]
``drives``                (T, R, D) float64     satisfaction of each drive in [0, 1]
``wellbeing``             (T, R) float64        well-being in [0, 1]
``balls``                 (T, B, 3) float64     ball positions (m)
``labels``                (T, R) str            ground-truth skill label ("" = none)
``qpos``                  (T, nq) float64       MuJoCo ``data.qpos`` (exact replay)
``qvel``                  (T, nv) float64       MuJoCo ``data.qvel``
========================  ====================  ==========================================

The JSON header holds ``format`` (``"sporadic-episode"``), ``version`` (int),
``actuator_names``, ``obs_fields``, ``drive_names``, ``control_dt``, ``n_robots``,
``n_balls``, ``world_config`` (the :class:`WorldConfig` fields, for rebuilding the world)
and ``meta`` (free user data, JSON-serialisable). Readers accept versions up to
:data:`FORMAT_VERSION` and refuse newer ones with a clear error. Files are written to a
temporary file beside the target and moved into place with :func:`os.replace`, so a
reader never sees a half-written episode.
"""

from __future__ import annotations

import dataclasses
import json
import os
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sporadic._arrays import Size

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "Episode",
    "EpisodeFormatError",
    "EpisodeRecorder",
]

FORMAT_NAME = "sporadic-episode"
#: Version written by this code; readers accept 1..FORMAT_VERSION.
FORMAT_VERSION = 1

_ARRAY_SPECS: dict[str, tuple[str, str]] = {
    # name: (shape signature, kind) -- T steps, R robots, B balls, D drives, Q nq, V nv
    "times": ("T", "f"),
    "robot_pose": ("T R 3", "f"),
    "actuators": ("T R 4", "f"),
    "commands": ("T R 4", "f"),
    "clipped": ("T R", "b"),
    "obs": ("T R 6", "f"),
    "ball_in_view": ("T R", "b"),
    "charger": ("T R 2", "f"),
    "battery": ("T R", "f"),
    "drives": ("T R D", "f"),
    "wellbeing": ("T R", "f"),
    "balls": ("T B 3", "f"),
    "labels": ("T R", "U"),
    "qpos": ("T Q", "f"),
    "qvel": ("T V", "f"),
}


class EpisodeFormatError(ValueError):
    """An episode file that is not a sporadic episode or has an unsupported version."""


def _jsonable(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


@dataclass(frozen=True)
class Episode:
    """A recorded episode: arrays over T control steps for R robots and B balls.

    See the module docstring for every field's shape and meaning. ``header`` holds the
    metadata (names, control step, world config, user ``meta``).
    """

    times: np.ndarray
    robot_pose: np.ndarray
    actuators: np.ndarray
    commands: np.ndarray
    clipped: np.ndarray
    obs: np.ndarray
    ball_in_view: np.ndarray
    charger: np.ndarray
    battery: np.ndarray
    drives: np.ndarray
    wellbeing: np.ndarray
    balls: np.ndarray
    labels: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    header: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        dims: dict[str, int] = {}
        for name, (sig, kind) in _ARRAY_SPECS.items():
            arr = np.asarray(getattr(self, name))
            if kind == "f":
                arr = arr.astype(float, copy=False)
            elif kind == "b":
                if arr.dtype != bool:
                    raise TypeError(f"Episode.{name} must be a bool array, got dtype {arr.dtype}")
            elif arr.dtype.kind != "U":
                if arr.size == 0:
                    arr = arr.astype("U1")
                else:
                    raise TypeError(f"Episode.{name} must be a str array, got dtype {arr.dtype}")
            axes = sig.split()
            if arr.ndim != len(axes):
                raise ValueError(
                    f"Episode.{name} must have shape ({', '.join(axes)}), got {arr.shape}"
                )
            for ax, n in zip(axes, arr.shape, strict=True):
                if ax.isdigit():
                    if n != int(ax):
                        raise ValueError(
                            f"Episode.{name} must have shape ({', '.join(axes)}), got {arr.shape}"
                        )
                elif dims.setdefault(ax, n) != n:
                    raise ValueError(
                        f"Episode.{name} has {ax}={n} but earlier fields have {ax}={dims[ax]} "
                        f"(shape {arr.shape}, expected ({', '.join(axes)}))"
                    )
            if kind == "f" and not np.all(np.isfinite(arr)):
                raise ValueError(f"Episode.{name} must be finite")
            arr = arr.copy()
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if dims.get("T", 0) > 1 and not np.all(np.diff(self.times) > 0):
            raise ValueError("Episode.times must be strictly increasing")
        header = dict(self.header)
        names = header.get("drive_names")
        if names is not None and len(names) != dims.get("D", 0):
            raise ValueError(
                f"header drive_names has {len(names)} names but drives has D={dims.get('D')}"
            )
        object.__setattr__(self, "header", header)

    def __len__(self) -> int:
        return int(self.times.shape[0])

    n_robots = Size("robot_pose", 1, "Number of robots R.")
    n_balls = Size("balls", 1, "Number of balls B.")

    @property
    def drive_names(self) -> tuple[str, ...]:
        """Names of the D drives, in the order of the ``drives`` axis."""
        return tuple(self.header.get("drive_names", ()))

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the episode to ``path`` (``.npz`` appended if missing), atomically.

        Returns
        -------
        Path
            The path written.
        """
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        header = {**self.header, "format": FORMAT_NAME, "version": FORMAT_VERSION}
        blob = json.dumps(_jsonable(header), sort_keys=True).encode("utf-8")
        arrays = {name: getattr(self, name) for name in _ARRAY_SPECS}
        arrays["header"] = np.frombuffer(blob, dtype=np.uint8)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez_compressed(fh, **arrays)
                fh.flush()
                os.fsync(fh.fileno())
            os.chmod(tmp, 0o644)  # mkstemp makes it private; an episode is a shared result
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Episode:
        """Read an episode written by :meth:`save`.

        Raises
        ------
        EpisodeFormatError
            If the file is not a sporadic episode, or was written by a newer version.
        """
        path = Path(path)
        try:
            npz = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as err:
            raise EpisodeFormatError(f"cannot read episode file {path}: {err}") from err
        with npz:
            if "header" not in npz.files:
                raise EpisodeFormatError(f"{path} is not a {FORMAT_NAME} file (no header)")
            try:
                header = json.loads(bytes(npz["header"]).decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError) as err:
                raise EpisodeFormatError(f"{path}: header is not valid JSON ({err})") from err
            if not isinstance(header, dict) or header.get("format") != FORMAT_NAME:
                raise EpisodeFormatError(
                    f"{path} is not a {FORMAT_NAME} file "
                    f"(format={header.get('format') if isinstance(header, dict) else None!r})"
                )
            version = header.get("version")
            if not isinstance(version, int) or version < 1:
                raise EpisodeFormatError(f"{path}: invalid format version {version!r}")
            if version > FORMAT_VERSION:
                raise EpisodeFormatError(
                    f"{path} has {FORMAT_NAME} version {version}, but this sporadic reads "
                    f"versions up to {FORMAT_VERSION}; upgrade sporadic to read it"
                )
            missing = [name for name in _ARRAY_SPECS if name not in npz.files]
            if missing:
                raise EpisodeFormatError(f"{path}: missing arrays {missing}")
            arrays = {name: npz[name] for name in _ARRAY_SPECS}
        return cls(**arrays, header=header)

    def world_config(self) -> Any:
        """The :class:`~sporadic.world.WorldConfig` the episode was recorded with.

        ``World(episode.world_config())`` rebuilds the world, e.g. to replay ``qpos``.
        """
        from sporadic.world.world import WorldConfig

        raw = dict(self.header.get("world_config") or {})
        if not raw:
            raise ValueError("episode header has no world_config; it was not recorded from a World")
        fields = {f.name for f in dataclasses.fields(WorldConfig)}
        unknown = set(raw) - fields
        if unknown:
            raise ValueError(
                f"episode world_config has fields {sorted(unknown)} that this WorldConfig "
                "does not know; it was recorded by another sporadic version"
            )
        return WorldConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in raw.items()})

    def step_slice(self, start: int | None = None, stop: int | None = None) -> Episode:
        """The steps ``start:stop`` as a new episode (same header)."""
        sl = slice(start, stop)
        return Episode(**{n: getattr(self, n)[sl] for n in _ARRAY_SPECS}, header=self.header)


# --------------------------------------------------------------------------- world access
def _n_robots(world: Any) -> int:
    return int(world.n_robots)


def _n_balls(world: Any) -> int:
    return int(world.n_balls)


def _drive_state(world: Any, i: int) -> tuple[tuple[str, ...], np.ndarray, float]:
    """(drive names, satisfactions (D,), well-being) of robot ``i``."""
    wb = world.wellbeing(i)
    names = tuple(wb.names)
    sat = np.asarray(wb.satisfaction, dtype=float).reshape(-1)
    return names, sat, float(wb.value)


def _world_config_dict(world: Any) -> dict[str, Any]:
    cfg = getattr(world, "config", None)
    return _jsonable(cfg) if cfg is not None else {}


class EpisodeRecorder:
    """Collects one :class:`Episode` from a running :class:`World`.

    Parameters
    ----------
    meta : mapping, optional
        JSON-serialisable user data stored in the header (seed, scenario name, ...).

    Examples
    --------
    In a run loop::

        rec = EpisodeRecorder(meta={"seed": 0})
        world.reset(seed=0)
        for _ in range(n):
            report = world.step(commands)
            rec.record(world, commands, labels=["approach_ball"], report=report)
        rec.episode().save("episode.npz")
    """

    def __init__(self, meta: Mapping[str, Any] | None = None) -> None:
        self.meta = dict(meta or {})
        self._rows: dict[str, list[np.ndarray]] = {name: [] for name in _ARRAY_SPECS}
        self._static: dict[str, Any] | None = None

    def __len__(self) -> int:
        return len(self._rows["times"])

    def record(
        self,
        world: Any,
        commands: np.ndarray,
        labels: Sequence[str | None] | str | None = None,
        report: Any = None,
    ) -> None:
        """Log the world's state after one control step.

        Parameters
        ----------
        world : World
            The world, right after ``world.step(commands)``.
        commands : array_like of shape (n_robots, 4)
            The commands given to that step, in ``ACTUATOR_NAMES`` order.
        labels : sequence of str or None, or str, optional
            Ground-truth skill label per robot (scripted robots); None or "" for none.
            A single str is allowed when there is one robot.
        report : StepReport, optional
            The step's report; its per-robot ``clipped`` flags are logged when present.
        """
        from sporadic.world.perception import OBS_FIELDS
        from sporadic.world.world import ACTUATOR_NAMES

        n_r, n_b = _n_robots(world), _n_balls(world)
        cmd = np.asarray(commands, dtype=float)
        if cmd.shape != (n_r, len(ACTUATOR_NAMES)):
            raise ValueError(
                f"commands must have shape ({n_r}, {len(ACTUATOR_NAMES)}), got {cmd.shape}"
            )
        if labels is None:
            labs = [""] * n_r
        elif isinstance(labels, str):
            if n_r != 1:
                raise ValueError(
                    f"labels must be a sequence of {n_r} strings (one per robot), got one str"
                )
            labs = [labels]
        else:
            labs = ["" if lab is None else str(lab) for lab in labels]
            if len(labs) != n_r:
                raise ValueError(f"labels must have one entry per robot ({n_r}), got {len(labs)}")
        clipped = np.zeros(n_r, dtype=bool)
        if report is not None and getattr(report, "clipped", None) is not None:
            clipped = np.asarray(report.clipped, dtype=bool).reshape(n_r, -1).any(axis=1)

        pose = np.array([world.robot_pose(i) for i in range(n_r)], dtype=float)
        act = np.array([world.actuator_values(i) for i in range(n_r)], dtype=float)
        percepts = [world.perceive(i) for i in range(n_r)]
        obs = np.array([p.vector() for p in percepts], dtype=float)
        in_view = np.array([bool(p.ball_in_view) for p in percepts], dtype=bool)
        charger = np.array([[p.d_c, p.theta_c] for p in percepts], dtype=float)
        battery = np.array([p.battery for p in percepts], dtype=float)
        drive_rows = [_drive_state(world, i) for i in range(n_r)]
        names = drive_rows[0][0]
        drives = np.array([row[1] for row in drive_rows], dtype=float).reshape(n_r, len(names))
        wellbeing = np.array([row[2] for row in drive_rows], dtype=float)
        balls = np.array([world.ball_position(j) for j in range(n_b)], dtype=float)

        if self._static is None:
            self._static = {
                "actuator_names": list(ACTUATOR_NAMES),
                "obs_fields": list(OBS_FIELDS),
                "drive_names": list(names),
                "control_dt": float(world.config.control_dt),
                "n_robots": n_r,
                "n_balls": n_b,
                "world_config": _world_config_dict(world),
            }
        row = {
            "times": np.float64(world.time),
            "robot_pose": pose,
            "actuators": act,
            "commands": cmd.copy(),
            "clipped": clipped,
            "obs": obs,
            "ball_in_view": in_view,
            "charger": charger,
            "battery": battery,
            "drives": drives,
            "wellbeing": wellbeing,
            "balls": balls.reshape(n_b, 3),
            "labels": np.array(labs, dtype=str),
            "qpos": np.array(world.data.qpos, dtype=float),
            "qvel": np.array(world.data.qvel, dtype=float),
        }
        for name, value in row.items():
            self._rows[name].append(value)

    def episode(self) -> Episode:
        """The recorded steps as an :class:`Episode`."""
        if self._static is None:
            raise ValueError("no step recorded yet; call record(world, commands) after each step")
        arrays = {}
        for name, rows in self._rows.items():
            if name == "labels":
                width = max(1, max(len(s) for r in rows for s in r))
                arrays[name] = np.array(rows, dtype=f"<U{width}")
            else:
                arrays[name] = np.stack(rows)
        return Episode(**arrays, header={**self._static, "meta": self.meta})
