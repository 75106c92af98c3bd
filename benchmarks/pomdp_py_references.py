"""Two reference speeds for benchmarks/bench_pouct.py, both pomdp_py's own code. Not part of the package.

* ``mos_example``: pomdp_py's bundled multi_object_search example itself
  (``pomdp_py.problems.multi_object_search``: OO states, deepcopy
  transitions, its laser sensor, its histogram belief, stock POUCT with its
  random rollout) on a 16×16 random world with one target, at the paper's
  depth 3, γ 0.9, c = 10000. Its POMDP is not ours (see FACTS.md on its
  sensor model), so it is a reference for the speed of "a model in the
  style of the example", not a like-for-like baseline; that is
  mos_style_baseline.py.
* ``floor``: stock pomdp_py POUCT (its compiled loop) on a POMDP whose
  models do nothing — one table lookup per call, an O(1) belief draw. No
  model run through pomdp_py's ``_simulate`` can be faster than this: it is
  the ceiling of any pomdp_py-based planner on the machine, at the same
  depth and branching (6 actions, 4 observations) as ours.
"""

from __future__ import annotations

import gc
import random
import sys
import time
import types


def _best(fn, reps: int) -> float:
    best = 0.0
    for r in range(reps):
        n, c = fn(r)
        best = max(best, n / c)
    return best


def mos_example(size: int = 16, sims: int = 300, reps: int = 3) -> float:
    """Best sims per CPU-second of pomdp_py's MOS example (one target, depth 3) over ``reps`` plans."""
    # Only its pygame visualisation needs pygame; the models do not.
    sys.modules.setdefault("pygame", types.ModuleType("pygame"))
    import pomdp_py
    from pomdp_py.problems.multi_object_search.env.env import make_laser_sensor
    from pomdp_py.problems.multi_object_search.example_worlds import random_world
    from pomdp_py.problems.multi_object_search.problem import MosOOPOMDP

    def once(r):
        random.seed(r)
        grid_map, robot = random_world(size, size, 1, size // 4)
        laser = make_laser_sensor(90, (1, 16), 0.5, False)  # 90° and 4 m at 0.25 m cells, as FanParams()
        problem = MosOOPOMDP(robot, sigma=0.05, epsilon=0.95, grid_map=grid_map, sensors={robot: laser},
                             prior="uniform", agent_has_map=True)
        planner = pomdp_py.POUCT(max_depth=3, discount_factor=0.9, num_sims=sims, planning_time=-1.0,
                                 exploration_const=10000.0, rollout_policy=problem.agent.policy_model)
        c = time.process_time()
        planner.plan(problem.agent)
        return planner.last_num_sims, time.process_time() - c

    return _best(once, reps)


def floor(sims: int = 20000, reps: int = 3) -> float:
    """Best sims per CPU-second of stock pomdp_py POUCT with models that do nothing."""
    import pomdp_py

    class S(pomdp_py.State):
        __slots__ = ("i",)
        __hash__ = object.__hash__
        __eq__ = object.__eq__

        def __init__(self, i):
            self.i = i

    class A(pomdp_py.Action):
        __hash__ = object.__hash__
        __eq__ = object.__eq__

        def __init__(self, i):
            self.i = i

    class O(pomdp_py.Observation):  # noqa: E742
        __hash__ = object.__hash__
        __eq__ = object.__eq__

    states, actions, obs = [S(i) for i in range(256)], [A(i) for i in range(6)], [O() for _ in range(4)]

    class T(pomdp_py.TransitionModel):
        def sample(self, s, a):
            return states[(s.i + a.i) & 255]

    class Om(pomdp_py.ObservationModel):
        def sample(self, s, a):
            return obs[s.i & 3]

    class R(pomdp_py.RewardModel):
        def sample(self, s, a, s2):
            return -1.0

    class P(pomdp_py.RolloutPolicy):
        def get_all_actions(self, state=None, history=None):
            return actions

        def rollout(self, state, history=None):
            return actions[0]

    class B(pomdp_py.GenerativeDistribution):
        def random(self):
            return states[random.randrange(256)]

    def once(r):
        random.seed(r)
        agent = pomdp_py.Agent(B(), P(), T(), Om(), R())
        planner = pomdp_py.POUCT(max_depth=3, num_sims=sims, planning_time=-1.0, discount_factor=0.9,
                                 exploration_const=100.0, rollout_policy=agent.policy_model)
        was = gc.isenabled()
        gc.disable()  # as planner=pouct does during a plan
        try:
            c = time.process_time()
            planner.plan(agent)
            return planner.last_num_sims, time.process_time() - c
        finally:
            if was:
                gc.enable()

    return _best(once, reps)


if __name__ == "__main__":
    print(f"pomdp_py MOS example, 16x16, 1 target, depth 3: {mos_example():.0f} sims/cpu-s")
    print(f"pomdp_py POUCT with do-nothing models (the floor): {floor():.0f} sims/cpu-s")
