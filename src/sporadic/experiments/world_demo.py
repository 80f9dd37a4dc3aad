"""The world part of ``make demo``: one scripted demonstration, recorded, filmed, plotted.

:func:`run_world_demo` runs :class:`~sporadic.skills.demonstrators.ScriptedDemonstrator`
(approach ball -> lift ball -> approach goal) for one robot and one ball from a seeded
random start, records every control step (:class:`~sporadic.world.EpisodeRecorder`, with
the demonstrator's active skill as the ground-truth label), and writes

* ``episode.npz`` -- the recording (format ``sporadic-episode``, see
  :mod:`sporadic.world.recording`);
* ``episode.mp4`` -- a camera following the robot, replayed from the recorded ``qpos``,
  with the true skill in a caption bar;
* ``perception.png`` -- the robot's perception o = (x_b, y_b, w_b, h_b, d_z, theta_z)
  over time, with the true skill shaded behind it and the no-ball-in-view steps marked
  (:func:`sporadic.report.fig_perception.plot_perception`);
* ``world_demo.json`` -- what happened (delivered, steps, time, labels' durations).

Every file is written atomically. The run is a function of ``seed``.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from sporadic.experiments.rundir import atomic_path, atomic_write_json
from sporadic.skills.demonstrators import ScriptedDemonstrator
from sporadic.skills.handcrafted import IDLE
from sporadic.world import EpisodeRecorder, World, WorldConfig, render_episode_video

__all__ = ["WorldDemoResult", "run_world_demo"]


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
    demo = ScriptedDemonstrator.from_world(world)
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
    from sporadic.report.fig_perception import SKILL_COLOURS, plot_perception
    from sporadic.report.videos import skill_captions

    episode = rec.episode()
    ep_path = episode.save(out / "episode.npz")
    video = out / "episode.mp4"
    with atomic_path(video) as tmp:
        render_episode_video(episode, world, tmp, width=video_size[0], height=video_size[1],
                             stride=video_stride, captions=skill_captions(episode))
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
