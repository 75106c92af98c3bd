"""A gymnasium ``Env`` of the household search task, for RL users.

    import gymnasium as gym
    import lcom_plugins.environments.household.gym_env  # registers the id
    env = gym.make("lcom/HouseholdSearch-v0", suite="paper")
    obs, info = env.reset(seed=0)

(or ``gym.make("lcom_plugins.environments.household.gym_env:lcom/HouseholdSearch-v0")``,
which imports this module itself).

Contract (the POMDP of docs/design.md §2):

* ``reset(seed=s)`` draws one task of the suite with the per-instance RNG
  (``options={"task_index": i}`` picks one); the robot stands at the task's start.
* Observation (a ``Dict``): ``rgb`` uint8 [H, W, 3], ``depth`` float32 [H, W]
  (metric z-depth, m), ``expression`` (Text), ``pose`` int64 [3] = (x, y, θ).
  The image is rendered after every action from the pose reached.
* Actions: ``Discrete(5 + W·H)`` on a W×H grid.
  ``0..3`` Move(N, E, S, W) (turn, then step if the cell is free), ``4`` Look,
  ``5 + i`` Find at flat cell index ``i = y·W + x``.
* Rewards: Move −2, Look −1, Find +1000 at the target's cell, else −1000.
* ``terminated`` on a correct Find or after ``max_finds`` (10) wrong ones;
  ``truncated`` after ``max_steps`` actions.
* ``info``: ``task_id``, ``target_cell`` (ground truth, for logging only),
  ``finds``, ``steps``, and ``segmentation`` / ``target_id`` when
  ``privileged=True``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from lcom.api import Pose, Rewards

from . import language
from .env import HouseholdEnv
from .render import ZFAR

ENV_ID = "lcom/HouseholdSearch-v0"
_R = Rewards()  # the core's rewards (lcom.model.problem.Rewards), not a copy of them
MOVE_REWARD, LOOK_REWARD, FIND_REWARD, FAIL_REWARD = _R.move, _R.look, _R.find_success, _R.find_failure


class HouseholdSearchEnv(gym.Env):
    """Object search in household scenes as a gymnasium environment (see the module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, suite: str = "paper", suite_seed: int = 0, max_steps: int = 100, max_finds: int = 10,
                 privileged: bool = False, render_mode: str | None = None, **env_kwargs: Any):
        self.household = HouseholdEnv(suite=suite, **env_kwargs)
        self._tasks = list(self.household.tasks(None, suite_seed))
        if not self._tasks:
            raise ValueError(f"suite {suite!r} has no tasks")
        self.grid_w, self.grid_h = self._tasks[0].grid.width, self._tasks[0].grid.height
        if any((t.grid.width, t.grid.height) != (self.grid_w, self.grid_h) for t in self._tasks):
            raise ValueError("all tasks of a gym suite must share one grid size (the action space depends on it)")
        self.max_steps, self.max_finds, self.privileged = int(max_steps), int(max_finds), bool(privileged)
        self.render_mode = render_mode
        H, W = self.household.height, self.household.width
        charset = "".join(sorted(set("".join(language.VOCABULARY)) | {" "}))
        self.observation_space = spaces.Dict({
            "rgb": spaces.Box(0, 255, (H, W, 3), np.uint8),
            "depth": spaces.Box(0.0, ZFAR, (H, W), np.float32),
            "expression": spaces.Text(max_length=200, charset=charset),
            "pose": spaces.Box(np.array([0, 0, 0]), np.array([self.grid_w - 1, self.grid_h - 1, 3]), (3,), np.int64),
        })
        self.action_space = spaces.Discrete(5 + self.grid_w * self.grid_h)
        self._task = None
        self._frame = None

    def _obs(self) -> dict:
        f = self._frame
        # copies: gymnasium users may keep and modify what they receive
        return {"rgb": f.rgb.copy(), "depth": f.depth.copy(), "expression": self._task.language,
                "pose": np.array(self._pose, dtype=np.int64)}

    def _info(self) -> dict:
        info = {"task_id": self._task.task_id, "target_cell": self._task.target_cell, "finds": self._finds,
                "steps": self._steps}
        if self.privileged:
            info["segmentation"] = self._frame.segmentation
            info["target_id"] = self._frame.target_id
        return info

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        i = (options or {}).get("task_index")
        if i is None:
            i = int(self.np_random.integers(len(self._tasks)))
        self._task = self._tasks[int(i)]
        self.household.reset(self._task)
        self._pose = self._task.start
        self._steps = self._finds = 0
        self._frame = self.household.observe(self._pose)
        return self._obs(), self._info()

    def step(self, action):
        if self._task is None:
            raise RuntimeError("call reset() before step()")
        a = int(action)
        if not self.action_space.contains(a):
            raise ValueError(f"action {action!r} is outside Discrete({self.action_space.n})")
        self._steps += 1
        terminated = False
        if a < 4:
            self._pose = self.household.move(self._task, self._pose, a)
            reward = MOVE_REWARD
        elif a == 4:
            reward = LOOK_REWARD
        else:
            x, y = (a - 5) % self.grid_w, (a - 5) // self.grid_w
            self._finds += 1
            hit = (x, y) == tuple(self._task.target_cell)
            reward = FIND_REWARD if hit else FAIL_REWARD
            terminated = hit or self._finds >= self.max_finds
        if a < 5:
            self._frame = self.household.observe(Pose(*self._pose))
        truncated = not terminated and self._steps >= self.max_steps
        return self._obs(), reward, terminated, truncated, self._info()

    def render(self):
        return None if self._frame is None else self._frame.rgb

    def close(self):
        self.household.close()


if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point=HouseholdSearchEnv, max_episode_steps=None)
