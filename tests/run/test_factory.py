"""lcom.run.factory: each part of a search is wired to the config value it must come from."""

import pytest

from lcom.model.grid import GridMap
from lcom.plugin.reference import PERFECT_NOISE
from lcom.run.config import compose
from lcom.run.factory import ConfigError, build_search, perfect_reference, search_problem


def room(w, h):
    return GridMap.from_text("\n".join(["." * w] * h))


def cfg(*extra):
    return compose(["env=grid", "detector=simulated", "planner=greedy", *extra])


def test_each_part_comes_from_its_own_config_key():
    c = cfg("discount=0.8", "delta=0.02", "rewards.move=-3.5", "fan.max_range=2", "noise=static",
            "repeat_looks=skip", "limits.max_steps=17")
    s = build_search(c)
    grid = room(6, 5)
    p = s.problem(grid)
    assert (p.discount, p.delta, p.rewards.move) == (0.8, 0.02, -3.5)
    assert p.fan.params.max_range == 2 and p.grid is grid
    assert p.repeat_looks_informative is False  # skip, although the simulated sensor's repeats are independent
    assert s.limits.max_steps == 17
    assert s.noise.mode == "static"
    # the planning sensor is the calibration's static values (simulated.yaml), not a per-look g_L
    assert p.planning_noise == s.noise.calibration.static
    assert (p.planning_noise.sigma, p.planning_noise.tpr, p.planning_noise.tnr) == (0.827, 0.6, 0.918)
    # the detector was handed the very calibration g_L reads
    assert s.detector._true_noise.calibration is s.noise.calibration
    assert type(s.planner).__name__ == "GreedyPlanner" and s.planner_name == "greedy"
    assert s.env is None and s.env_name is None  # not asked for


def test_the_planner_plans_with_the_problems_discount():
    pytest.importorskip("pomdp_py")
    s = build_search(cfg("planner=pouct", "discount=0.7", "planner.num_sims=5"))
    p = s.problem(room(5, 5))
    s.planner.reset(p, 0)
    assert s.planner._pouct.discount_factor == pytest.approx(0.7)


def test_repeat_looks_auto_follows_the_detector_given():
    c = cfg()
    s = build_search(c)
    grid = room(5, 5)
    assert s.problem(grid).repeat_looks_informative is True  # the simulated sensor's draws are independent
    perfect, pnoise = perfect_reference()
    ref = s.problem(grid, s.fan(grid), detector=perfect, noise=pnoise)
    assert ref.repeat_looks_informative is False and ref.planning_noise == PERFECT_NOISE
    assert ref.fan is s.problem(grid).fan  # one table per map


def test_a_recordings_fan_is_used_as_given():
    c = cfg("fan.max_range=2")
    s = build_search(c, planner=False)
    grid = room(6, 6)
    own = s.problem(room(6, 6)).fan
    other = build_search(cfg("fan.max_range=4"), planner=False).fan(grid)
    p = search_problem(c, grid, s.noise, s.detector, other)
    assert p.fan is other and p.fan.params.max_range == 4 != own.params.max_range
    assert s.planner is None


def test_the_environment_and_its_hints():
    s = build_search(cfg("hint_confidence=0"), env=True)
    task = s.env.tasks(1, 0)[0]
    assert s.hints(task) == ([], None)
    assert s.env_name == "grid" and s.detector_label == "simulated"


def test_a_detector_that_needs_images_is_refused_before_it_is_built():
    with pytest.raises(ConfigError, match="needs RGB-D images"):
        build_search(cfg("detector=vild"), env=True)


def test_a_profiled_sensor_is_labelled_with_the_detector_it_imitates():
    s = build_search(cfg("detector.profile=vild"), planner=False)
    assert s.detector_label == "simulated:vild"
    assert s.noise.mode == "evidence"  # auto: the borrowed calibration has fitted densities
    assert s.detector._true_noise.calibration is s.noise.calibration
