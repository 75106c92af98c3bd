"""Household rendering: metric depth, camera agreement, masks, determinism, env conformance, GL errors."""

from __future__ import annotations

import ctypes.util
import os
import subprocess
import sys

import numpy as np
import pytest

from lcom.model.camera import Camera, robot_camera_pose
from lcom.model.grid import Direction, Pose

pytest.importorskip("mujoco")
pytestmark = pytest.mark.render

from lcom_plugins.environments.household import objects as lib  # noqa: E402
from lcom_plugins.environments.household import suites  # noqa: E402
from lcom_plugins.environments.household.env import HouseholdEnv  # noqa: E402
from lcom_plugins.environments.household.generate import generate_scene  # noqa: E402
from lcom_plugins.environments.household.scene import Scene  # noqa: E402


@pytest.fixture(scope="module")
def renderer():
    from lcom_plugins.environments.household.render import SceneRenderer

    r = SceneRenderer(320, 240, 90.0)
    yield r
    r.close()


def empty_room(objects=(), n: int = 16) -> Scene:
    """A walled n×n room with no furniture and the given objects (category, colour, size, cell, yaw)."""
    rows = ["#" * n] + ["#" + "." * (n - 2) + "#"] * (n - 2) + ["#" * n]
    objs = []
    for cat, colour, size, (x, y), yaw in objects:
        objs.append({"category": cat, "colour": colour, "size": size, "cell": [x, y],
                     "pos": [(x + 0.5) * 0.25, (y + 0.5) * 0.25, 0.0], "yaw": float(yaw), "support": "floor",
                     "room": 0})
    return Scene.from_dict({
        "seed": 0, "width": n, "height": n, "resolution": 0.25, "grid": rows,
        "rooms": [{"type": "living_room", "x0": 1, "y0": 1, "x1": n - 2, "y1": n - 2, "floor_rgb1": [0.6, 0.5, 0.4],
                   "floor_rgb2": [0.5, 0.4, 0.3], "floor_texture": "flat", "wall_rgb": [0.9, 0.9, 0.9]}],
        "furniture": [], "objects": objs, "light_dir": [0.2, 0.1, -1.0], "light_diffuse": 0.6, "ambient": 0.3,
    })


def test_depth_is_metric_z_depth(renderer):
    """A box of known size at a known distance; a wall facing the camera; the floor: all exact z-depths."""
    s = empty_room([("box", "red", "medium", (8, 8), 0.0)])
    renderer.load(s)
    pose = Pose(3, 8, int(Direction.E))
    h = 0.3
    T = robot_camera_pose(pose, s.gridmap, height=h, pitch_deg=0.0)
    rgb, depth, seg = renderer.render(T)
    k = renderer.intrinsics
    cam_x = 3.5 * 0.25
    # the box's front face (0.18 m box centred in cell 8) is perpendicular to the optical axis
    face = (8.5 * 0.25 - 0.09) - cam_x
    m = seg == 0
    assert m.sum() > 500
    assert np.median(depth[m]) == pytest.approx(face, abs=2e-3)
    assert (np.abs(depth[m] - face) < 3e-3).mean() > 0.6
    # the east wall's inner face at x = 15 * 0.25: constant z-depth along the horizon row (not Euclidean range)
    wall = 15 * 0.25 - cam_x
    row = int(round(k.cy))
    # (the east wall fills bearings within ±29° here; the side walls lie beyond)
    half = k.fx * np.tan(np.radians(27.0))
    cols = [u for u in range(k.width) if seg[row, u] == -1 and abs(u - k.cx) < half]
    assert len(cols) > 100
    assert np.allclose(depth[row, cols], wall, atol=3e-3)
    # the floor: z = h · fy / (v − cy) for pitch 0
    for u in (int(k.cx) - 60, int(k.cx) + 60):  # clear of the box and of the side walls
        for v in range(int(k.cy) + 30, k.height, 17):
            assert depth[v, u] == pytest.approx(h * k.fy / (v - k.cy), rel=3e-3)


def test_fovy_matches_intrinsics(renderer):
    """The box's true corners project (lcom.model.camera.Camera.project) onto the mask's extremes."""
    s = empty_room([("box", "blue", "large", (9, 8), 0.0)])
    renderer.load(s)
    T = robot_camera_pose(Pose(3, 8, int(Direction.E)), s.gridmap, height=0.9, pitch_deg=20.0)
    cam = Camera(renderer.intrinsics, T)
    _, _, seg = renderer.render(T)
    ys, xs = np.nonzero(seg == 0)
    half, top = 0.09 * 1.25, 0.17 * 1.25  # the box category is 0.18 x 0.18 x 0.17 m at scale 1
    assert lib.category("box").height * 1.25 == pytest.approx(top)
    cx, cy = 9.5 * 0.25, 8.5 * 0.25
    corners = np.array([[cx + dx, cy + dy, z] for dx in (-half, half) for dy in (-half, half) for z in (0, top)])
    uv = np.array([cam.project(p)[:2] for p in corners])
    assert xs.min() == pytest.approx(uv[:, 0].min(), abs=1.5)
    assert xs.max() == pytest.approx(uv[:, 0].max(), abs=1.5)
    assert ys.min() == pytest.approx(uv[:, 1].min(), abs=1.5)
    assert ys.max() == pytest.approx(uv[:, 1].max(), abs=1.5)


def _backproject_pixels(cam: Camera, us, vs, zs) -> np.ndarray:
    k = cam.intrinsics
    p = np.stack([(us - k.cx) * zs / k.fx, (vs - k.cy) * zs / k.fy, zs], 1)
    return p @ cam.T_world_cam[:3, :3].T + cam.T_world_cam[:3, 3]


def _views(scene: Scene, stride: int = 3):
    cells = scene.gridmap.cells
    for y in range(1, scene.height - 1, stride):
        for x in range(1, scene.width - 1, stride):
            if cells[y, x] == 0:
                for t in range(4):
                    yield Pose(x, y, t)


def test_masks_backproject_onto_their_objects_and_centroids_land_in_the_cell(renderer):
    """Every pixel of instance i lies on object i's solid; the h_L recipe (mask centroid + mean depth,
    backprojected with lcom.model.camera) lands in the object's cell."""
    checked = landed = 0
    for t in suites.build_suite("paper", 0, n=8)[::2]:
        s = t.scene
        renderer.load(s)
        for pose in _views(s):
            T = robot_camera_pose(pose, s.gridmap, 1.1, 20.0)
            cam = Camera(renderer.intrinsics, T)
            _, depth, seg = renderer.render(T)
            for i in np.unique(seg[(seg >= 0) & (seg < 1000)]):
                o = s.objects[int(i)]
                vs, us = np.nonzero(seg == i)
                pts = _backproject_pixels(cam, us.astype(float), vs.astype(float), depth[vs, us].astype(float))
                r_xy = np.hypot(pts[:, 0] - o.pos[0], pts[:, 1] - o.pos[1])
                assert (r_xy <= o.radius + 0.01).all(), (o, r_xy.max())
                height = lib.category(o.category).height * lib.SIZES[o.size]
                assert (pts[:, 2] >= o.pos[2] - 0.01).all() and (pts[:, 2] <= o.pos[2] + height + 0.01).all()
                if len(us) >= 40:
                    p = cam.backproject(us.mean(), vs.mean(), float(depth[vs, us].mean()))
                    hit = s.gridmap.world_to_cell(p[0], p[1]) == tuple(o.cell)
                    checked += 1
                    landed += hit
                    # objects smaller than a cell always land in it; bigger ones (a pillow spans
                    # two cells) may, when seen from the side, have their visible centroid next door
                    assert hit or o.radius > 0.1, (o, p)
    assert checked >= 100
    assert landed / checked >= 0.95, f"{checked - landed} of {checked} centroids left their cell"


def test_same_seed_same_pixels_and_json_round_trip(tmp_path, renderer):
    from lcom_plugins.environments.household.render import SceneRenderer

    a = generate_scene(21)
    b = generate_scene(21)
    p = tmp_path / "scene.json"
    a.save(str(p))
    c = Scene.load(str(p))
    pose = next(iter(_views(a)))
    T = robot_camera_pose(pose, a.gridmap, 1.1, 20.0)
    renderer.load(a)
    ra = renderer.render(T)
    other = SceneRenderer(320, 240, 90.0)
    try:
        other.load(b)
        rb = other.render(T)
        other.load(c)
        rc = other.render(T)
    finally:
        other.close()
    for x, y, z in zip(ra, rb, rc):
        assert np.array_equal(x, y) and np.array_equal(x, z)
    # and a different seed gives a different picture
    renderer.load(generate_scene(22))
    assert not np.array_equal(renderer.render(T)[0], ra[0])


def test_environment_conformance_and_frames():
    from lcom.plugin.testing import check_environment

    env = HouseholdEnv(suite="smoke", width=160, height=120)
    try:
        tasks = check_environment(env, n=2, seed=0)
        env.reset(tasks[0])
        f = env.observe(tasks[0].start)
        assert f.rgb.shape == (120, 160, 3) and f.rgb.dtype == np.uint8
        assert f.depth.shape == (120, 160) and f.depth.dtype == np.float32 and (f.depth > 0).all()
        assert f.segmentation.dtype == np.int32 and f.target_id == tasks[0].info["target_index"]
        assert f.camera.intrinsics.width == 160
        assert np.allclose(f.camera.T_world_cam, robot_camera_pose(tasks[0].start, tasks[0].grid, 1.1, 20.0))
        assert f.rgb.std() > 10  # not a blank image
    finally:
        env.close()


def test_sensor_noise_is_seeded():
    env = HouseholdEnv(suite="smoke", width=80, height=60, depth_noise=0.01, rgb_noise=4.0)
    clean = HouseholdEnv(suite="smoke", width=80, height=60)
    try:
        t = env.tasks(1, 0)[0]
        frames = []
        for e in (env, env, clean):
            e.reset(t)
            frames.append(e.observe(t.start))
        assert np.array_equal(frames[0].depth, frames[1].depth) and np.array_equal(frames[0].rgb, frames[1].rgb)
        rel = np.abs(frames[0].depth - frames[2].depth) / frames[2].depth
        assert 0.002 < rel.mean() < 0.02
    finally:
        env.close()
        clean.close()


def _run_py(code: str, gl: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, MUJOCO_GL=gl)
    env.pop("PYOPENGL_PLATFORM", None)
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)


_MAKE = ("from lcom_plugins.environments.household.render import SceneRenderer, RenderBackendError\n"
         "try:\n    SceneRenderer(32, 24)\nexcept RenderBackendError as e:\n    print('ERR', e)\n")


def test_invalid_gl_backend_is_a_clear_error():
    out = _run_py(_MAKE, "bogus").stdout
    assert "ERR" in out and "MUJOCO_GL" in out and "egl" in out and "libosmesa6" in out


@pytest.mark.skipif(ctypes.util.find_library("OSMesa") is not None, reason="OSMesa is installed here")
def test_missing_osmesa_says_what_to_install():
    out = _run_py(_MAKE, "osmesa").stdout
    assert "ERR" in out and "apt-get install libosmesa6" in out


def test_gym_wrapper_by_id():
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    import lcom_plugins.environments.household.gym_env as ge

    env = gym.make(ge.ENV_ID, suite="smoke", width=80, height=60)
    try:
        check_env(env.unwrapped, skip_render_check=True)
        obs, info = env.reset(seed=3, options={"task_index": 0})
        assert obs["rgb"].shape == (60, 80, 3) and isinstance(obs["expression"], str)
        w = env.unwrapped.grid_w
        tx, ty = info["target_cell"]
        _, r, term, trunc, _ = env.step(4)
        assert r == -1.0 and not term
        wrong = 5 + ((ty * w + tx + 1) % (w * env.unwrapped.grid_h))
        _, r, term, _, info = env.step(wrong)
        assert r == -1000.0 and not term and info["finds"] == 1
        _, r, term, _, _ = env.step(5 + ty * w + tx)
        assert r == 1000.0 and term
    finally:
        env.close()
