"""A straightforward pomdp_py model of the search POMDP, in the style of pomdp_py's
multi_object_search example: the baseline that benchmarks/bench_pouct.py measures
planner=pouct against. Not part of the package.

What makes it "MOS style" (and slow), on purpose:

* states hold their attributes in a dict; hash and equality rebuild a tuple;
* the transition model ``copy.deepcopy``-s the state, then edits the copy;
* actions and observations are compared by name / value, not by identity;
* the observation model recomputes V(r) membership from the fan table and
  samples with the core's numpy LCOM sampler on every call;
* the belief is a ``pomdp_py.Histogram`` over every candidate cell (its
  ``random()`` scans all states);
* stock ``pomdp_py.POUCT`` with its ``RandomRollout``.

The POMDP is the same (same T, R, the same static-noise fan model of
docs/design.md §4, the same action set: 4 Moves, Look and Find over the top-k
cells), so sims/s compare like for like.
"""

from __future__ import annotations

import copy
import random

import numpy as np
import pomdp_py

from lcom.model.grid import Pose
from lcom.model.observation_model import LCOM


class MosState(pomdp_py.State):
    def __init__(self, pose, target, found=False):
        self.attributes = {"pose": tuple(pose), "target": tuple(target), "found": bool(found)}

    def __hash__(self):
        return hash((self.attributes["pose"], self.attributes["target"], self.attributes["found"]))

    def __eq__(self, other):
        return isinstance(other, MosState) and self.attributes == other.attributes


class MosAction(pomdp_py.Action):
    def __init__(self, name, core):
        self.name, self.core = name, core

    def __hash__(self):
        return hash(self.name)

    def __eq__(self, other):
        return isinstance(other, MosAction) and self.name == other.name


class MosObservation(pomdp_py.Observation):
    def __init__(self, z):
        self.z = z  # (x, y), "NULL" or "NONE" / "NOT_FOUND" / "FOUND"

    def __hash__(self):
        return hash(self.z)

    def __eq__(self, other):
        return isinstance(other, MosObservation) and self.z == other.z


class MosTransition(pomdp_py.TransitionModel):
    def __init__(self, grid):
        self.grid = grid

    def sample(self, state, action):
        nxt = copy.deepcopy(state)
        if state.attributes["found"]:
            return nxt
        if action.name.startswith("move"):
            p = self.grid.move(Pose(*state.attributes["pose"]), action.core.direction)
            nxt.attributes["pose"] = tuple(p)
        elif action.name.startswith("find") and action.core.cell == state.attributes["target"]:
            nxt.attributes["found"] = True
        return nxt


class MosObservationModel(pomdp_py.ObservationModel):
    def __init__(self, problem, rng):
        self.problem, self.lcom, self.rng = problem, LCOM(problem), rng

    def sample(self, next_state, action):
        a = next_state.attributes
        if action.name == "look" and not a["found"]:
            z = self.lcom.sample(Pose(*a["pose"]), a["target"], self.problem.planning_noise, self.rng)
            return MosObservation("NULL" if z is None else tuple(z))
        if action.name.startswith("find"):
            return MosObservation("FOUND" if a["found"] else "NOT_FOUND")
        return MosObservation("NONE")


class MosReward(pomdp_py.RewardModel):
    def __init__(self, rewards):
        self.r = rewards

    def sample(self, state, action, next_state):
        if state.attributes["found"]:
            return 0.0
        if action.name.startswith("move"):
            return self.r.move
        if action.name == "look":
            return self.r.look
        return self.r.find_success if action.core.cell == state.attributes["target"] else self.r.find_failure


class MosPolicy(pomdp_py.RolloutPolicy):
    def __init__(self, actions):
        self.actions = actions

    def get_all_actions(self, state=None, history=None):
        return self.actions

    def rollout(self, state, history=None):
        return random.sample(self.actions, 1)[0]


def build_baseline(problem, belief, pose, core_actions, num_sims, seed=0):
    """(planner, agent) for the MOS-style model; ``core_actions`` the same action set as pouct's root."""
    random.seed(seed)
    actions = [MosAction(str(a).lower(), a) for a in core_actions]
    probs = belief.probs
    hist = {MosState(pose, problem.grid.unflat(i)): float(probs[i]) for i in np.flatnonzero(probs > 0)}
    agent = pomdp_py.Agent(
        pomdp_py.Histogram(hist),
        MosPolicy(actions),
        MosTransition(problem.grid),
        MosObservationModel(problem, np.random.default_rng(seed)),
        MosReward(problem.rewards),
    )
    planner = pomdp_py.POUCT(
        max_depth=3, discount_factor=problem.discount, num_sims=num_sims, planning_time=-1.0,
        exploration_const=10000.0, rollout_policy=agent.policy_model,
    )
    return planner, agent
