"""The approach-charger skill: learned by the pipeline, wrapped to charge on arrival."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sporadic.skills.charger import ChargeOnArrival
from sporadic.skills.explore import learn_approach_charger, reach_charger
from sporadic.strategy import Agent
from sporadic.world import World


class Straight:
    """Drive straight at 0.4 m/s; done after ``n`` steps (or never, ``n=None``)."""

    name = "approach_charger"

    def __init__(self, n: int | None):
        self.n = n

    def error(self, obs):
        return obs.d_c

    def start(self, obs):
        self.k = 0

    def act(self, obs, actuators):
        self.k += 1
        return np.array([0.4, 0.0, 1.0, 0.0])

    def done(self, obs):
        return self.n is not None and self.k >= self.n


def _facing_the_charger(w, distance):
    cx, cy = w.charger_center
    w.reset(seed=0, robot_poses=[[cx + distance, cy, math.pi]], ball_positions=[[2.0, -2.0]])


def test_charge_on_arrival_stops_on_the_spot_and_waits_until_full():
    w = World()
    _facing_the_charger(w, 1.5)
    w.energy_drives[0].battery = 0.7
    agent = Agent(w, [ChargeOnArrival(Straight(None))], seed=0)
    run = agent.run_skill(0)
    assert run.end == "done" and run.obs_to.battery >= 0.98
    # stopped where it arrived (0.35 m from the centre), not driven through the spot
    assert 0.15 <= run.obs_to.d_c <= 0.36


def test_charge_on_arrival_restarts_a_skill_that_ended_off_the_spot():
    w = World()
    runs = {}
    for retry in (0.0, 30.0):
        _facing_the_charger(w, 2.0)
        w.energy_drives[0].battery = 0.9
        skill = ChargeOnArrival(Straight(10), retry=retry)  # each try drives about 0.3 m
        runs[retry] = Agent(w, [skill], seed=0).run_skill(0)
        assert (skill.restarts == 0) if retry == 0.0 else (skill.restarts >= 3)
    assert runs[0.0].obs_to.d_c > 1.5  # one try, then done off the spot
    assert runs[30.0].obs_to.d_c <= 0.36 and runs[30.0].obs_to.battery >= 0.98


@pytest.mark.parametrize("seeds", [(1, 2)])
def test_learned_charger_on_a_small_budget_reaches_the_spot_from_random_starts(seeds):
    # half the benchmark's 2,000 traces, learned with two seeds: the rate over all their
    # runs, and none of them far below it (a small budget varies by seed; 11 s of CPU a
    # seed, most of it physics: learning seeds 1-5 gave 0.9, 0.9, 1.0, 0.9, 0.8)
    w = World()
    rates = []
    for seed in seeds:
        skill = learn_approach_charger(w, 1000, rng=seed).skill
        r = reach_charger(w, ChargeOnArrival(skill, full=0.0), 10, rng=7)
        assert np.all(r.time[r.success] < 60.0)
        rates.append(r.rate)
    assert np.mean(rates) >= 0.85 and min(rates) >= 0.7, rates


@pytest.mark.slow
def test_learned_charger_reaches_the_spot_from_95_percent_of_random_starts():
    w = World()
    skill = learn_approach_charger(w, 2000, rng=1).skill
    r = reach_charger(w, ChargeOnArrival(skill, full=0.0), 200, rng=11)
    assert r.rate >= 0.95, r.rate
    # and round the platform: from beside it with the platform in the way (0.80 measured
    # with these seeds; a charger driving straight at the spot managed 0.00-0.20)
    behind = reach_charger(w, ChargeOnArrival(skill, full=0.0), 20, rng=101,
                           starts="behind_platform")
    assert behind.rate >= 0.6, behind.rate
