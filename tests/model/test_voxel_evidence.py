"""The evidence model over voxels (lcom.model.voxel_observation.VoxelEvidenceModel) against its per-case equations,
its sampler against its likelihood, and the 2D evidence model where the geometry coincides."""

import math

import numpy as np
import pytest

from lcom.model.evidence import ConfidenceDensities, ConfidenceError, EvidenceParams
from lcom.model.fan import FanParams, FanTable
from lcom.model.frustum import FrustumParams, FrustumTable, Pose3
from lcom.model.grid import WALL, GridMap
from lcom.model.noise import NoiseParams
from lcom.model.observation_model import EvidenceModel
from lcom.model.problem import SearchProblem
from lcom.model.voxel_observation import VoxelEvidenceModel, VoxelLCOM
from lcom.model.voxels import VoxelMap, random_room

DELTA = 1e-3
# densities over c ∈ [0, 1] per event (tp, wp, miss, fp, tn), linear between two knots
DENS = ConfidenceDensities([0.0, 1.0], np.array([[0.5, 1.5], [1.0, 1.0], [1.5, 0.5], [1.2, 0.8], [1.6, 0.4]]))
EV = EvidenceParams(0.9, 0.6, 0.15, 0.8, DENS)  # σ, TPR, wrong place, TNR


@pytest.fixture(scope="module")
def table():
    vmap = random_room(0, width=8, height=7, levels=4, level_height=0.5, furniture=5, shelves=4)
    return FrustumTable(vmap, FrustumParams(max_range=1.5, min_range=0.25))


def by_hand(table, pose, z, c, o) -> float:
    """p(z, c | o, r) of one voxel o from the per-case equations, with loops over V."""
    vm = table.vmap
    view = [vm.unflat(i) for i in table.voxels(pose)]
    n = len(view)
    unit = vm.level_height / vm.grid.resolution
    q = dict(zip(("tp", "wp", "miss", "fp", "tn"), DENS.at(c)))
    miss = 1 - EV.tpr - EV.wrong_place

    def g(a, b):
        return math.exp(-((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + ((a[2] - b[2]) * unit) ** 2) / (2 * EV.sigma))

    if z is None:
        return miss * (1 - DELTA) * q["miss"] if o in view else EV.tnr * (1 - DELTA) * q["tn"]
    if o in view:
        return (EV.tpr * q["tp"] * g(z, o) / sum(g(zz, o) for zz in view)
                + (EV.wrong_place * q["wp"] + miss * DELTA * q["miss"]) / n)
    return ((1 - EV.tnr) * q["fp"] + EV.tnr * DELTA * q["tn"]) / n


def _poses(table, at_least=4):
    return [table.pose_of(i) for i in range(table.n_poses) if table.indptr[i + 1] - table.indptr[i] >= at_least]


def test_the_likelihood_is_its_equations_voxel_by_voxel(table):
    model = VoxelEvidenceModel(VoxelLCOM(table, DELTA), EV)
    vm = table.vmap
    rng = np.random.default_rng(0)
    poses = _poses(table)
    holdable = np.flatnonzero(vm.holdable.ravel())
    for k in range(6):
        pose = poses[int(rng.integers(len(poses)))]
        view = table.voxels(pose)
        z = None if k % 3 == 0 else vm.unflat(int(rng.choice(view)))
        c = float(rng.random())
        like = model.likelihood(pose, z, c)
        for o in rng.choice(np.union1d(view, holdable), size=25):
            assert like[o] == pytest.approx(by_hand(table, pose, z, c, vm.unflat(int(o))), rel=1e-12)
    with pytest.raises(ConfidenceError, match="finite number"):
        model.likelihood(poses[0], None, float("nan"))


def test_samples_follow_the_likelihood(table):
    """z's frequencies given the target match Σ over c of p(z, c | o): the likelihood integrated over c."""
    model = VoxelEvidenceModel(VoxelLCOM(table, DELTA), EV)
    vm = table.vmap
    pose = max(_poses(table), key=lambda p: table.voxels(p).size)
    view = table.voxels(pose)
    rng = np.random.default_rng(1)
    for target in (vm.unflat(int(view[view.size // 2])),
                   vm.unflat(int(next(i for i in np.flatnonzero(vm.holdable.ravel()) if i not in set(view))))):
        n = 40_000
        counts: dict = {}
        events: dict = {}
        for _ in range(n):
            z, c, e = model.sample(pose, target, rng)
            counts[z] = counts.get(z, 0) + 1
            events[e] = events.get(e, 0) + 1
            assert 0.0 <= c <= 1.0
        # integrating the densities over c leaves the event rates: the LCOM-like p(z | o) with these rates
        ti = vm.flat(*target)
        in_view = ti in set(view)
        miss = 1 - EV.tpr - EV.wrong_place
        lcom = VoxelLCOM(table, DELTA)
        _, pts, eta = lcom.normalisers(pose, EV.sigma)
        nv = view.size
        if in_view:
            j = int(np.searchsorted(view, ti))
            gauss = np.exp(-((pts - pts[j]) ** 2).sum(axis=1) / (2 * EV.sigma)) * eta[j]
            p = EV.tpr * gauss + (EV.wrong_place + miss * DELTA) / nv
            p_null = miss * (1 - DELTA)
            assert events.get("tp", 0) / n == pytest.approx(EV.tpr, abs=0.01)
        else:
            p = np.full(nv, ((1 - EV.tnr) + EV.tnr * DELTA) / nv)
            p_null = EV.tnr * (1 - DELTA)
            assert set(events) <= {"fp", "tn"} and events["fp"] / n == pytest.approx(1 - EV.tnr, abs=0.01)
        assert counts.get(None, 0) / n == pytest.approx(p_null, abs=0.01)
        best = int(np.argmax(p))
        assert counts.get(vm.unflat(int(view[best])), 0) / n == pytest.approx(p[best], abs=0.01)


@pytest.mark.parametrize("seed", [0, 1])
def test_one_level_at_pitch_zero_gives_the_2d_evidence_model_on_a_map_of_walls(seed):
    rng = np.random.default_rng(seed)
    cells = (rng.random((10, 10)) < 0.15).astype(np.int8) * WALL
    cells[5, 5] = 0
    g = GridMap(cells)
    problem = SearchProblem(g, FanTable(g, FanParams(max_range=1.5)), NoiseParams(0.827, 0.6, 0.9), delta=DELTA)
    table = FrustumTable(VoxelMap.from_grid(g, levels=1),
                         FrustumParams(vfov_deg=10, max_range=1.5, pitches_deg=(0.0,), heights=(0.125,)))
    flat, voxel = EvidenceModel(problem, EV), VoxelEvidenceModel(VoxelLCOM(table, DELTA), EV)
    poses = [p for p in g.free_poses() if problem.fan.size(p) > 2]
    for step in range(12):
        pose = poses[int(rng.integers(len(poses)))]
        z = None if step % 3 == 0 else g.unflat(int(rng.choice(problem.view(pose))))
        c = float(rng.random())
        like2 = flat.likelihood(pose, z, c)
        like3 = voxel.likelihood(Pose3(*pose), None if z is None else (*z, 0), c)
        assert np.allclose(like3, like2, rtol=1e-12, atol=0)
