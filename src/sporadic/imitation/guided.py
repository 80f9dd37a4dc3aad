r"""Guided exploration: learn the missing skill from the hints of RECOGNIZE (DESIGN.md Sec. 6).

The paper stops at the hints; this package closes the loop, in two modules:

* :mod:`sporadic.imitation.gaps` -- the gap analysis, pure functions over arrays: which
  perception dimensions a missing link changed (:func:`moved_dimensions`; those the
  imitator's own skills move are measured by running them, :func:`own_moved_dimensions`, in
  the explorers' module), the exploration
  goal (:func:`exploration_goal`), the start condition (:func:`start_condition`), the
  sub-gaps of a link that needs more than one new skill (:func:`subgap_links`), and the
  hints (:func:`gap_hints`);
* :mod:`sporadic.imitation.explorers` -- exploring from the start condition and learning
  the skill (:class:`GapExplorer`, :func:`learn_gap_skill`), and the unguided baseline
  (:class:`UnguidedExplorer`, :func:`learn_unguided_skill`).

What belongs to the strategy -- adding the learned skill to the agent's SMDP and crediting
:math:`\Gamma` (:func:`sporadic.strategy.integrate_skill`), and the episodes of the delivery
task (:func:`sporadic.strategy.delivery_trials`, :func:`sporadic.strategy.practice`) -- is in
:mod:`sporadic.strategy`. This module gathers the two imitation modules' names.
"""

# a facade: its names are the two modules' (and the explorers' rest wrapper)
from sporadic.imitation import explorers as _explorers
from sporadic.imitation import gaps as _gaps
from sporadic.imitation.explorers import *  # noqa: F403
from sporadic.imitation.gaps import *  # noqa: F403
from sporadic.skills.wrappers import FromRest as FromRest
from sporadic.skills.wrappers import gripper_at_rest as gripper_at_rest

__all__ = sorted([*_gaps.__all__, *_explorers.__all__, "FromRest", "gripper_at_rest"])
