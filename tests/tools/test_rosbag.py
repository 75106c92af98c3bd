"""ROS 2 bags (rosbags, no ROS): a bag of household RGB-D looks replays with the detections of the frames it holds."""

import math
import subprocess
import sys

import numpy as np
import pytest

rosbags = pytest.importorskip("rosbags")

from lcom.tools.rosbag import matrix_quaternion, quaternion_matrix  # noqa: E402


def test_quaternions_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        R = quaternion_matrix(*q)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        back = np.array(matrix_quaternion(R))
        assert np.allclose(back, q) or np.allclose(back, -q)  # q and −q are one rotation
    np.testing.assert_allclose(quaternion_matrix(0, 0, math.sin(math.pi / 4), math.cos(math.pi / 4)),
                               [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)  # 90° about z by hand


def write_bag(path, frames, depth_mm=False):
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    Image, Info, PoseStamped = T["sensor_msgs/msg/Image"], T["sensor_msgs/msg/CameraInfo"], T["geometry_msgs/msg/PoseStamped"]
    Header, Time, RoI = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"], T["sensor_msgs/msg/RegionOfInterest"]
    Pose, Point, Quat = T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"]
    with Writer(path, version=8) as w:
        c = {name: w.add_connection(topic, cls.__msgtype__, typestore=ts) for name, topic, cls in (
            ("rgb", "/camera/color/image_raw", Image), ("info", "/camera/color/camera_info", Info),
            ("depth", "/camera/depth/image_raw", Image), ("pose", "/camera/pose", PoseStamped))}
        for i, f in enumerate(frames):
            t = 10 + i
            h = Header(stamp=Time(sec=t, nanosec=0), frame_id="camera")
            k = f.camera.intrinsics
            rgb = Image(header=h, height=k.height, width=k.width, encoding="rgb8", is_bigendian=0, step=k.width * 3,
                        data=np.ascontiguousarray(f.rgb).reshape(-1))
            if depth_mm:
                d = np.round(f.depth * 1000).astype(np.uint16)
                dep = Image(header=h, height=k.height, width=k.width, encoding="16UC1", is_bigendian=0,
                            step=k.width * 2, data=d.view(np.uint8).reshape(-1))
            else:
                dep = Image(header=h, height=k.height, width=k.width, encoding="32FC1", is_bigendian=0,
                            step=k.width * 4, data=np.ascontiguousarray(f.depth, np.float32).view(np.uint8).reshape(-1))
            info = Info(header=h, height=k.height, width=k.width, distortion_model="plumb_bob", d=np.zeros(5),
                        k=k.K.reshape(-1), r=np.eye(3).reshape(-1), p=np.zeros(12), binning_x=0, binning_y=0,
                        roi=RoI(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False))
            x, y, z = f.camera.T_world_cam[:3, 3]
            qx, qy, qz, qw = matrix_quaternion(f.camera.T_world_cam[:3, :3])
            pose = PoseStamped(header=h, pose=Pose(position=Point(x=x, y=y, z=z),
                                                   orientation=Quat(x=qx, y=qy, z=qz, w=qw)))
            ns = t * 1_000_000_000
            for name, msg in (("rgb", rgb), ("info", info), ("depth", dep), ("pose", pose)):
                w.write(c[name], ns, ts.serialize_cdr(msg, msg.__msgtype__))


@pytest.fixture(scope="module")
def household_looks():
    household = pytest.importorskip("lcom_plugins.environments.household")
    from lcom.model.fan import FanTable
    from lcom.model.navigation import poses_seeing

    env = household.HouseholdEnv(suite="smoke")
    try:
        task = env.tasks(1, 0)[0]
        env.reset(task)
        fan = FanTable(task.grid)
        poses = [fan.pose_of(int(i)) for i in poses_seeing(fan, task.target_cell)[:3]] + [task.start]
        frames = [env.observe(p) for p in poses]
    finally:
        env.close()
    return task, poses, frames


@pytest.mark.render
def test_a_bag_of_household_looks_replays_with_the_frames_own_detections(household_looks, tmp_path):
    from lcom.model.fan import FanParams, FanTable
    from lcom.model.problem import SearchProblem
    from lcom.plugin.host import build, get_plugin_host
    from lcom.run.config import compose
    from lcom.run.factory import noise_model, section
    from lcom.tools.rosbag import camera_grid_pose, read_frames, replay_frames

    task, poses, frames = household_looks
    write_bag(tmp_path / "bag", frames)
    got = read_frames(tmp_path / "bag")
    assert len(got) == len(frames)
    for g, f, p in zip(got, frames, poses):
        assert np.array_equal(g.rgb, f.rgb) and np.array_equal(g.depth, f.depth)
        np.testing.assert_allclose(g.camera.T_world_cam, f.camera.T_world_cam, atol=1e-9)
        assert camera_grid_pose(task.grid, g.camera) == p  # the camera's cell and heading
    cfg = compose(["detector=vild"])
    name, kw = section(cfg, "detector")
    noise = noise_model(cfg, name, kw)
    det = build(get_plugin_host().detectors.get(name), kw)
    r = replay_frames(got, task.grid, task.language, det, noise, cfg, tuple(task.target_cell))
    problem = SearchProblem(task.grid, FanTable(task.grid, FanParams(**cfg.fan)), noise.planning_params)
    direct = [det.detect(f, task.language, problem) for f in frames]
    assert [row["z"] for row in r["rows"]] == [list(d.cell) if d.cell else None for d in direct]
    assert [row["c"] for row in r["rows"]] == [d.confidence for d in direct]
    assert r["looks"] == len(frames) and 0 < r["final_mass"] <= 1


@pytest.mark.render
def test_the_replay_command_reads_a_bag_with_millimetre_depth(household_looks, tmp_path, capsys):
    from lcom.tools import replay

    task, _, frames = household_looks
    write_bag(tmp_path / "bag", frames, depth_mm=True)
    (tmp_path / "map.txt").write_text(task.grid.to_text())
    x, y = task.target_cell
    # in process (the command's own code, where a mutation test sees it); the error case below as a command
    assert replay.main(["--bag", str(tmp_path / "bag"), "--map", str(tmp_path / "map.txt"), "--resolution",
                        str(task.grid.resolution), "--language", task.language, "--target", f"{x},{y}",
                        "detector=vild"]) == 0
    out = capsys.readouterr().out
    assert f"{len(frames)} looks through vild" in out and "mass on the target" in out
    bad = subprocess.run([sys.executable, "-m", "lcom.replay", "--bag", str(tmp_path / "bag"), "--map",
                          str(tmp_path / "map.txt"), "--language", "x", "--rgb-topic", "/nope"],
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "has no topic ['/nope']" in bad.stderr
