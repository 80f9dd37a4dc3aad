"""``sporadic demo``: the paper's experiment end to end on a small budget.

Stages, each written into the one run directory:

1. *World*: one scripted demonstration (approach ball, lift ball, approach goal) recorded,
   filmed from the overview camera and plotted with its true skill labels.
2. *Sporadic imitation* (Sec. 4-5): the imitator learns approach ball by the skill pipeline
   and its strategy by living in the world (it has no lift), observes one demonstration
   with a lift and one push control episode, and RECOGNIZEs both with both decoders and the
   two baselines; the Fig. 5 timeline of the lift episode.
3. *Guided exploration* (beyond the paper): from the missing link the imitator builds an
   exploration goal and a start condition, explores there over all its actuators, learns
   the skill it lacks, adds it to its strategy and is tested on the task; its learning
   curve (task success against exploration spent).

The run directory ends with ``metrics.json``, ``figures/`` (the demonstration's perception,
Fig. 5, the learning curve), ``video/`` (the scripted demonstration, the observed one with
the true and the recognised skill, the imitator's own delivery) and ``report.html`` (built
by the CLI after the stage returns).
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from typing import Any, ClassVar

from sporadic.experiments.limits import Limits, at_least, check_limits, even, greater_than, in_range
from sporadic.experiments.registry import register
from sporadic.experiments.rundir import RunDir


@dataclass(frozen=True)
class DemoConfig:
    """Budget of ``sporadic demo``."""

    seed: int = 0
    """Seed of every random choice in the demo (starts, exploration, noise)."""
    video_width: int = 640
    """Width of the videos (px, even)."""
    video_height: int = 480
    """Height of the videos (px, even)."""
    max_steps: int = 900
    """Longest scripted demonstration, in 0.1 s control steps."""
    approach_ball_traces: int = 1000
    """Exploration traces from which the imitator learns approach ball (Sec. 3.2)."""
    life_seconds: float = 1500.0
    """Simulated seconds the imitator lives with its skills to learn its strategy."""
    guided_budget: float = 3000.0
    """Simulated seconds of guided exploration (and practice) before the demo stops."""
    guided_tests: int = 10
    """Test episodes per success measurement of the guided imitator."""
    final_tests: int = 20
    """Test episodes, from fresh starts, of the guided imitator's final task success."""
    observe_steps: int = 1200
    """Longest observed demonstration (lift, push and control episodes), in 0.1 s steps."""
    noise_draws: int = 8
    """Draws of the bootstrap of the observation noise per observed episode."""

    LIMITS: ClassVar[Limits] = {
        "seed": at_least(0), "video_width": even(in_range(16, 4096)),
        "video_height": even(in_range(16, 4096)), "max_steps": at_least(2),
        "approach_ball_traces": at_least(1), "life_seconds": greater_than(0),
        "guided_budget": greater_than(0), "guided_tests": at_least(1),
        "final_tests": at_least(0), "observe_steps": at_least(2), "noise_draws": at_least(2),
    }

    def __post_init__(self) -> None:
        check_limits(self)


@register("demo", config=DemoConfig)
def demo(config: DemoConfig, run: RunDir) -> dict[str, Any]:
    """The paper's experiment end to end on a small budget (make demo)."""
    from sporadic.experiments.world_demo import run_world_demo

    log = run.logger
    log.info("stage 1: scripted demonstration in the MuJoCo world (seed %d)", config.seed)
    work = run.path / "world"
    result = run_world_demo(
        work,
        seed=config.seed,
        max_steps=config.max_steps,
        video_size=(config.video_width, config.video_height),
    )
    shutil.copyfile(result.video, run.video_path("demonstration"))
    shutil.copyfile(result.plot, run.figure_path("demonstration_perception"))
    run.write_text(
        "figures/demonstration_perception.txt",
        "The demonstrator's perception o = (x_b, y_b, w_b, h_b, d_z, theta_z) over one "
        "scripted episode, shaded by its true skill.\n"
    )
    metrics: dict[str, Any] = {
        "demonstration_delivered": bool(result.delivered),
        "demonstration_sim_time_s": float(result.sim_time),
        "demonstration_tipped": bool(result.tipped),
    }
    log.info("demonstration: delivered=%s in %.1f s", result.delivered, result.sim_time)

    from sporadic.experiments.paper import PaperConfig, run_paper_demo

    log.info("stage 2: the imitator learns, observes one demonstration, and recognises it")
    imitator = {
        "imitator_seed": config.seed,
        "approach_ball_traces": config.approach_ball_traces,
        "life_seconds": config.life_seconds,
    }
    paper_cfg = PaperConfig(seed=config.seed, max_steps=config.observe_steps,
                            noise_draws=config.noise_draws, **imitator)
    paper = run_paper_demo(run.path / "paper", paper_cfg, log=log)
    shutil.copyfile(run.path / "paper" / "fig5.png", run.figure_path("fig5_recognition"))
    _recognition_video(run, config)
    run.write_text(
        "figures/fig5_recognition.txt",
        "Fig. 5: the demonstrator's true skills (top) against what the imitator understood "
        "with each decoder: B (its approach ball), G (its approach goal), and the missing "
        "link it cannot explain.\n",
    )
    metrics["imitator"] = paper["imitator"]
    for variant in ("lift", "push"):
        metrics[variant] = paper[variant]

    from sporadic.experiments.guided import GuidedConfig, guided_trial

    log.info("stage 3: guided exploration of the missing link (%.0f s)", config.guided_budget)
    metrics["guided"] = guided_trial(
        GuidedConfig(
            seed=config.seed,
            **imitator,
            cache_dir=str(run.path / "paper"),
            budget=config.guided_budget,
            n_test=config.guided_tests,
            n_final=config.final_tests,
            video=True,
        ),
        run,
    )
    metrics["guided"]["n_final"] = config.final_tests
    _learning_curve(run, metrics["guided"], config)
    return metrics


def _recognition_video(run: RunDir, config: DemoConfig) -> None:
    """The observed lift episode, filmed following the demonstrator, captioned true/recognised."""
    from sporadic.report.videos import recognised_classes, recognition_video
    from sporadic.world import Episode

    paper = run.path / "paper"
    episode = Episode.load(paper / "lift.npz")
    classes = recognised_classes(paper / "lift_recognised.json")["viterbi"]
    path = run.video_path("recognition")
    with run.atomic_path(path) as tmp:
        recognition_video(episode, classes, tmp, size=(config.video_width, config.video_height))
    run.set_caption(path, "The demonstration the imitator watched (its field of view in yellow "
                    "on the floor), with the skill the demonstrator ran and what the imitator "
                    "understood of each step (exact decoder).")


def _learning_curve(run: RunDir, guided: dict[str, Any], config: DemoConfig) -> None:
    """Task success against the exploration spent on the missing link."""
    from sporadic.report.fig_learning import plot_learning_curves

    curve = guided.get("curve") or []
    if not curve:
        return
    path = run.figure_path("learning_curve")
    plot_learning_curves({"guided": [curve]}, path, cap=config.guided_budget,
                         title="Learning the missing skill from the missing link")
    run.set_caption(path, "Task success (test episodes from fresh starts) against the "
                    "simulated seconds of exploration spent on the missing link; dashed: the "
                    "success goal, dotted: the budget.")
