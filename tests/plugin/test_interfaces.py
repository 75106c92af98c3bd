"""lcom/plugin/interfaces.py: the default behaviour the abstract interfaces give a plugin that does not override it."""

from lcom.model.grid import Direction, GridMap, Pose
from lcom.plugin.interfaces import Detector, Environment, Planner, Task
from lcom.plugin.testing import small_problem


class _Env(Environment):
    def tasks(self, n, seed):
        return []

    def reset(self, task):
        pass

    def observe(self, pose):
        raise NotImplementedError  # not called here


def test_the_default_move_is_the_grids_deterministic_T():
    grid = GridMap.from_text("""
        #####
        #...#
        #.=.#
        #####
    """)
    task = Task("t", grid, Pose(1, 1, 0), (3, 2), "the mug")
    env = _Env()
    # north is up in the text, so y = 1 is the row "#.=.#": east of (1, 1) is furniture (turn in place),
    # north of it is free (turn and step), south of it is the wall
    assert env.move(task, Pose(1, 1, 0), int(Direction.E)) == Pose(1, 1, int(Direction.E))
    assert env.move(task, Pose(1, 1, 0), int(Direction.N)) == Pose(1, 2, int(Direction.N))
    assert env.move(task, Pose(1, 1, 0), int(Direction.S)) == Pose(1, 1, int(Direction.S))
    assert env.move(task, Pose(1, 2, 0), int(Direction.E)) == Pose(2, 2, int(Direction.E))
    assert env.hints(task) == [] and env.close() is None and not env.renders_images


def test_the_default_planner_reset_keeps_the_problem_and_detectors_need_images():
    class P(Planner):
        def plan(self, belief, pose):
            raise NotImplementedError

    problem = small_problem()
    p = P()
    p.reset(problem, seed=3)
    assert p.problem is problem

    class D(Detector):
        def detect(self, frame, language, problem):
            raise NotImplementedError

    d = D()
    assert d.needs_images and not d.independent_repeats and D.train_from_config is None
    assert d.reset(None, 0) is None and d.set_calibration(None) is None
