"""The voxel LCOM against its equations written out per state, and against the 2D LCOM where they coincide."""

import math

import numpy as np
import pytest

from lcom.model.belief import Belief
from lcom.model.fan import FanParams, FanTable
from lcom.model.frustum import FrustumParams, FrustumTable, Pose3
from lcom.model.grid import WALL, GridMap
from lcom.model.noise import NoiseParams
from lcom.model.observation_model import LCOM, ObservationError
from lcom.model.problem import SearchProblem
from lcom.model.voxel_belief import VoxelBelief
from lcom.model.voxel_observation import VoxelLCOM
from lcom.model.voxels import VoxelMap, random_room

NOISE = NoiseParams(0.827, 0.7, 0.8)
DELTA = 1e-3


@pytest.fixture(scope="module")
def table():
    # 0.5 m levels (twice the cell): the Gaussian's vertical unit is then two cells
    vmap = random_room(0, width=8, height=7, levels=4, level_height=0.5, furniture=5, shelves=4)
    return FrustumTable(vmap, FrustumParams(max_range=1.5, min_range=0.25))


def poses_with_a_view(table, at_least=4, levels=1):
    """The poses whose V holds ``at_least`` voxels on ``levels`` or more height levels."""
    return [table.pose_of(i) for i in range(table.n_poses) if table.indptr[i + 1] - table.indptr[i] >= at_least
            and np.unique(table.vmap.coords(table.indices[table.indptr[i] : table.indptr[i + 1]])[:, 2]).size >= levels]


def likelihood_by_hand(table, pose, z, noise, o) -> float:
    """p(z | o, r) of one voxel o, from the per-case equations, with loops over V."""
    vm = table.vmap
    view = [vm.unflat(i) for i in table.voxels(pose)]
    n = len(view)
    unit = vm.level_height / vm.grid.resolution

    def g(a, b):
        return math.exp(-((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + ((a[2] - b[2]) * unit) ** 2) / (2 * noise.sigma))

    if z is None:
        return (1 - noise.tpr) * (1 - DELTA) if o in view else noise.tnr * (1 - DELTA)
    if o in view:
        return noise.tpr * g(z, o) / sum(g(zz, o) for zz in view) + (1 - noise.tpr) * DELTA / n
    return (1 - noise.tnr) / n + noise.tnr * DELTA / n


def test_each_observation_distribution_sums_to_one(table):
    model = VoxelLCOM(table, DELTA)
    holdable = np.flatnonzero(table.vmap.holdable_mask)
    for pose in poses_with_a_view(table)[::9]:
        total = model.likelihood(pose, None, NOISE)[holdable].copy()
        for i in table.voxels(pose):
            total += model.likelihood(pose, table.vmap.unflat(i), NOISE)[holdable]
        assert np.allclose(total, 1.0, atol=1e-12), pose


def test_the_update_is_bayes_rule_over_the_states_one_by_one(table):
    rng = np.random.default_rng(0)
    vm = table.vmap
    model = VoxelLCOM(table, DELTA)
    belief = VoxelBelief(vm)
    states = [vm.unflat(i) for i in np.flatnonzero(vm.holdable_mask)]
    by_hand = {o: 1 / len(states) for o in states}
    poses = poses_with_a_view(table, levels=2)  # so that the Gaussian's vertical unit matters
    truth = states[7]
    for step in range(8):
        pose = poses[int(rng.integers(len(poses)))]
        z = model.sample(pose, truth, NOISE, rng) if step % 2 else vm.unflat(int(rng.choice(table.voxels(pose))))
        belief.update(model.likelihood(pose, z, NOISE))
        post = {o: likelihood_by_hand(table, pose, z, NOISE, o) * b for o, b in by_hand.items()}
        s = sum(post.values())
        by_hand = {o: v / s for o, v in post.items()}
        for o, want in by_hand.items():
            assert belief.prob(o) == pytest.approx(want, rel=1e-9, abs=1e-15)
    assert belief.probs[~vm.holdable_mask].sum() == 0


def test_a_null_look_scales_the_odds_of_the_view_by_the_miss_to_true_negative_ratio(table):
    model = VoxelLCOM(table, DELTA)
    belief = VoxelBelief(table.vmap, np.random.default_rng(3).random(table.vmap.n_voxels))
    for pose in poses_with_a_view(table)[:: 17][:6]:
        view = table.voxels(pose)
        m = belief.mass(view)
        belief.update(model.likelihood(pose, None, NOISE))
        m2 = belief.mass(view)
        assert (m2 / (1 - m2)) / (m / (1 - m)) == pytest.approx((1 - NOISE.tpr) / NOISE.tnr, rel=1e-12)
        assert belief.probs.sum() == pytest.approx(1.0, abs=1e-14)


def test_samples_follow_the_likelihood(table):
    model = VoxelLCOM(table, DELTA)
    rng = np.random.default_rng(1)
    pose = max(poses_with_a_view(table), key=table.size)
    view = table.voxels(pose)
    for target in (table.vmap.unflat(view[len(view) // 2]), table.vmap.unflat(int(np.flatnonzero(
            table.vmap.holdable_mask & ~np.isin(np.arange(table.vmap.n_voxels), view))[0]))):
        n = 20000
        draws = [model.sample(pose, target, NOISE, rng) for _ in range(n)]
        t = table.vmap.flat(*target)
        for z in [None, *(table.vmap.unflat(i) for i in view[:: max(1, len(view) // 6)])]:
            p = model.likelihood(pose, z, NOISE)[t]
            freq = sum(d == z for d in draws) / n
            assert abs(freq - p) < 4 * math.sqrt(p * (1 - p) / n) + 1e-3, (target, z)


def test_a_detection_outside_the_view_is_refused(table):
    model = VoxelLCOM(table, DELTA)
    pose = poses_with_a_view(table)[0]
    outside = next(table.vmap.unflat(i) for i in np.flatnonzero(table.vmap.holdable_mask)
                   if i not in set(table.voxels(pose).tolist()))
    with pytest.raises(ObservationError, match="not in the visible volume V"):
        model.likelihood(pose, outside, NOISE)
    with pytest.raises(ObservationError):
        model.likelihood(pose, (99, 0, 0), NOISE)


@pytest.mark.parametrize("seed", [0, 1])
def test_one_level_at_pitch_zero_gives_the_2d_lcom_on_a_map_of_walls(seed):
    rng = np.random.default_rng(seed)
    cells = (rng.random((10, 10)) < 0.15).astype(np.int8) * WALL
    cells[5, 5] = 0
    g = GridMap(cells)
    problem = SearchProblem(g, FanTable(g, FanParams(max_range=1.5)), NOISE, delta=DELTA)
    table = FrustumTable(VoxelMap.from_grid(g, levels=1),
                         FrustumParams(vfov_deg=10, max_range=1.5, pitches_deg=(0.0,), heights=(0.125,)))
    flat, voxel = LCOM(problem), VoxelLCOM(table, DELTA)
    b2, b3 = Belief(g), VoxelBelief(table.vmap)
    poses = [p for p in g.free_poses() if problem.fan.size(p) > 2]
    for step in range(12):
        pose = poses[int(rng.integers(len(poses)))]
        view = problem.view(pose)
        z = None if step % 3 == 0 else g.unflat(int(rng.choice(view)))
        like2 = flat.likelihood(pose, z, NOISE)
        like3 = voxel.likelihood(Pose3(*pose), None if z is None else (*z, 0), NOISE)
        assert np.allclose(like3, like2, rtol=1e-12, atol=0)
        b2.update(like2)
        b3.update(like3)
    assert np.allclose(b3.marginal(), b2.probs, rtol=1e-10, atol=1e-15)
