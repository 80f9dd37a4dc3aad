"""The world part of ``make demo``: one scripted demonstration, recorded, filmed, plotted.

:func:`run_world_demo` runs :class:`~sporadic.skills.handcrafted.ScriptedDemonstrator`
(approach ball -> lift ball -> approach goal) for one robot and one ball from a seeded
random start, records every control step (:class:`~sporadic.world.EpisodeRecorder`, with
the demonstrator's active skill as the ground-truth label), and writes

* ``episode.npz`` -- the recording (format ``sporadic-episode``, see
  :mod:`sporadic.world.recording`);
* ``episode.mp4`` -- the ``overview`` camera, replayed from the recorded ``qpos``;
* ``perception.png`` -- the robot's perception o = (x_b, y_b, w_b, h_b, d_z, theta_z)
  over time, with the true skill shaded behind it and the no-ball-in-view steps marked;
* ``world_demo.json`` -- what happened (delivered, steps, time, labels' durations).

Every file is written atomically. The run is a function of ``seed``.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from sporadic.experiments.rundir import atomic_path, atomic_write_json
from sporadic.skills.handcrafted import IDLE, ScriptedDemonstrator
from sporadic.world import Episode, EpisodeRecorder, World, WorldConfig, render_episode_video

__all__ = ["WorldDemoResult", "plot_perception", "run_world_demo"]

SKILL_COLOURS = {
    "approach_ball": "#9ecae1",
    "lift_ball": "#fdae6b",
    "approach_goal": "#a1d99b",
}
"""Shading of each ground-truth skill in the perception plot."""


@dataclass(frozen=True)
class WorldDemoResult:
    """Paths written by :func:`run_world_demo` and what happened.

    Attributes
    ----------
    episode, video, plot, summary : Path
        ``episode.npz``, ``episode.mp4``, ``perception.png``, ``world_demo.json``.
    delivered : bool
        Whether the ball came to rest on the platform.
    steps : int
        Control steps recorded.
    sim_time : float
        Simulated seconds.
    tipped : bool
        Whether the robot tipped over (the episode then stopped).
    """

    episode: Path
    video: Path
    plot: Path
    summary: Path
    delivered: bool
    steps: int
    sim_time: float
    tipped: bool


def _spans(labels: np.ndarray) -> list[tuple[int, int, str]]:
    """Maximal runs ``(start, stop, label)`` of equal labels."""
    out: list[tuple[int, int, str]] = []
    start = 0
    for k in range(1, len(labels) + 1):
        if k == len(labels) or labels[k] != labels[start]:
            out.append((start, k, str(labels[start])))
            start = k
    return out


def plot_perception(episode: Episode, path: str | os.PathLike[str], robot: int = 0) -> Path:
    """Plot robot ``robot``'s perception over time with the true skill shaded; PNG.

    Parameters
    ----------
    episode : Episode
        A recording.
    path : str or PathLike
        Output ``.png`` file, written atomically.
    robot : int
        Which robot's perception.

    Returns
    -------
    Path
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    fields = episode.header.get("obs_fields", ["x_b", "y_b", "w_b", "h_b", "d_z", "theta_z"])
    units = {"h_b": "m", "d_z": "m", "theta_z": "rad"}
    t = episode.times
    labels = episode.labels[:, robot]
    spans = _spans(labels)
    no_ball = ~episode.ball_in_view[:, robot]
    fig, axes = plt.subplots(len(fields), 1, figsize=(9, 1.6 * len(fields)), sharex=True)
    dt = float(episode.header.get("control_dt", 0.1))
    for k, (ax, name) in enumerate(zip(axes, fields, strict=True)):
        for a, b, lab in spans:
            if lab in SKILL_COLOURS:
                ax.axvspan(t[a] - dt, t[b - 1], color=SKILL_COLOURS[lab], alpha=0.6, lw=0)
        y = episode.obs[:, robot, k]
        ax.plot(t, y, color="k", lw=1.0)
        if k < 3 and no_ball.any():
            ax.plot(t[no_ball], y[no_ball], "|", color="#d62728", ms=4)
        unit = units.get(name)
        ax.set_ylabel(f"{name} ({unit})" if unit else name)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    handles = [Patch(color=c, alpha=0.6, label=n) for n, c in SKILL_COLOURS.items()]
    handles.append(plt.Line2D([], [], marker="|", ls="", color="#d62728", label="no ball in view"))
    fig.suptitle("perception o of the demonstrator, true skill shaded", y=0.995)
    fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.97), ncol=4,
               frameon=False, fontsize=8)
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.95))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path


def run_world_demo(
    out_dir: str | os.PathLike[str],
    seed: int = 0,
    *,
    max_steps: int = 900,
    settle_steps: int = 20,
    video_size: tuple[int, int] = (640, 480),
    video_stride: int = 1,
) -> WorldDemoResult:
    """Run, record, film and plot one scripted demonstration.

    Parameters
    ----------
    out_dir : str or PathLike
        Directory for the four files (created).
    seed : int
        Seeds the random start (robot pose, ball position).
    max_steps : int
        Longest episode, in control steps (900 = 90 s).
    settle_steps : int
        Steps recorded after the demonstrator is done, to show the ball at rest.
    video_size : (int, int)
        Width and height of the video, even numbers.
    video_stride : int
        Film every ``video_stride``-th step (the video stays real time).

    Returns
    -------
    WorldDemoResult
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed must be an int, got {type(seed).__name__}")
    if max_steps < 1 or settle_steps < 0:
        raise ValueError(
            f"max_steps must be >= 1 and settle_steps >= 0, got {max_steps}, {settle_steps}"
        )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cfg = WorldConfig()
    world = World(cfg)
    world.reset(seed=int(seed))
    demo = ScriptedDemonstrator(cfg.platform_center, cfg.charger_center, cfg.platform_size)
    rec = EpisodeRecorder(meta={"seed": int(seed), "demonstrator": "ScriptedDemonstrator"})
    obs = world.perceive(0)
    demo.reset(obs)
    delivered = tipped = False
    after = 0
    for _ in range(max_steps):
        cmd = demo.act(obs, world.actuator_values(0))[None, :]
        # the label is the skill that produced this command; none once the task is done
        label = "" if demo.current_skill == IDLE else demo.current_skill
        report = world.step(cmd)
        rec.record(world, cmd, [label], report=report)
        delivered = delivered or bool(report.deliveries)
        if report.tipped[0]:
            tipped = True
            break
        if demo.finished:
            after += 1
            if after > settle_steps:
                break
        obs = world.perceive(0)
    episode = rec.episode()
    ep_path = episode.save(out / "episode.npz")
    video = out / "episode.mp4"
    with atomic_path(video) as tmp:
        render_episode_video(episode, world, tmp, width=video_size[0], height=video_size[1],
                             stride=video_stride)
    plot = plot_perception(episode, out / "perception.png")
    durations = {
        lab: round(float(np.sum(episode.labels[:, 0] == lab)) * cfg.control_dt, 3)
        for lab in SKILL_COLOURS
    }
    result = WorldDemoResult(
        episode=ep_path,
        video=video,
        plot=plot,
        summary=out / "world_demo.json",
        delivered=delivered and any(world.ball_on_platform(j) for j in range(world.n_balls)),
        steps=len(episode),
        sim_time=float(world.time),
        tipped=tipped,
    )
    atomic_write_json(result.summary, {**asdict(result), "seed": int(seed),
                                       "skill_seconds": durations})
    return result
