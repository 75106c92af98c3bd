"""lcom/plugin/interfaces.py: the default behaviour the abstract interfaces give a plugin that does not override it."""

import numpy as np

from lcom.model.grid import WALL, Direction, GridMap, Pose
from lcom.plugin.interfaces import Detection, Detector, Environment, Frame, Planner, Task, group_tasks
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


def test_the_default_detect_many_is_one_detect_per_expression_on_the_same_frame():
    calls = []

    class D(Detector):
        def detect(self, frame, language, problem):
            calls.append((frame, language, problem))
            return Detection(None, float(len(language)))

    frame, problem = Frame(Pose(1, 1, 0)), small_problem()
    out = D().detect_many(frame, ["a mug", "the blue book"], problem)
    assert out == [Detection(None, 5.0), Detection(None, 13.0)]
    assert calls == [(frame, "a mug", problem), (frame, "the blue book", problem)]


def _task(tid, cell, scene=None, grid=None, start=None):
    grid = grid or small_problem().grid
    return Task(tid, grid, start or Pose(1, 1, 0), cell, f"the thing at {cell}", scene=scene, info={"id": tid})


def test_group_tasks_joins_consecutive_tasks_of_one_scene_with_distinct_cells():
    grid = small_problem().grid
    cand = [grid.unflat(int(i)) for i in np.flatnonzero(grid.candidate_mask)[:6]]
    walled = grid.cells.copy()
    walled[tuple(reversed(cand[5]))] = WALL
    other = GridMap(walled)  # another map: the same size, one cell walled
    walled = grid.cells.copy()
    walled[tuple(reversed(cand[4]))] = WALL
    third = GridMap(walled)
    s1, s2 = object(), object()
    tasks = [_task("a", cand[0], s1, start=Pose(2, 1, 1)), _task("b", cand[0], s1), _task("c", cand[1], s1),
             _task("d", cand[2], s1), _task("e", cand[3], s2), _task("f", cand[4], s2), _task("g", cand[0], grid=third),
             _task("h", cand[1], grid=GridMap(third.cells)), _task("i", cand[2], grid=other)]
    out = group_tasks(tasks, 2)
    # b repeats a's cell (skipped); d is left alone in its scene; g and h have no scene but equal maps; i another map
    assert [t.task_id for t in out] == ["a-n2", "e-n2", "g-n2"]
    first = out[0]
    assert first.pairs == ((f"the thing at {cand[0]}", cand[0]), (f"the thing at {cand[1]}", cand[1]))
    assert first.language == f"the thing at {cand[0]} and the thing at {cand[1]}"
    assert first.start == Pose(2, 1, 1) and first.target_cell == cand[0] and first.scene is s1
    assert first.info == {"id": "a", "targets": [{"id": "a"}, {"id": "c"}]} and first.grid is tasks[0].grid
    assert [t.task_id for t in group_tasks(tasks, 3)] == ["a-n3"]  # a, c, d; no other run of three
    assert [t.task_id for t in group_tasks(tasks[:4], 1)] == ["a-n1", "b-n1", "c-n1", "d-n1"]
