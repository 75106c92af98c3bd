"""The voxel belief: its prior, its 2D marginal, failed Finds, and its errors."""

import numpy as np
import pytest

from lcom.model.belief import BeliefError
from lcom.model.voxel_belief import VoxelBelief
from lcom.model.voxels import random_room


@pytest.fixture(scope="module")
def vmap():
    return random_room(2, width=8, height=7, levels=4)


def test_uniform_over_the_holdable_voxels(vmap):
    b = VoxelBelief(vmap)
    hold = vmap.holdable_mask
    assert np.allclose(b.probs[hold], 1 / hold.sum()) and not b.probs[~hold].any()
    assert b.entropy() == pytest.approx(np.log(hold.sum()))
    with pytest.raises(ValueError):
        b.probs[0] = 1.0


def test_the_marginal_sums_the_levels_of_each_cell(vmap):
    rng = np.random.default_rng(0)
    b = VoxelBelief(vmap, rng.random(vmap.n_voxels))
    m = b.marginal()
    assert m.shape == (vmap.n_cells,) and m.sum() == pytest.approx(1.0)
    for y in range(vmap.grid.height):
        for x in range(vmap.grid.width):
            want = sum(b.prob((x, y, k)) if vmap.holdable[k, y, x] else 0.0 for k in range(vmap.levels))
            assert m[vmap.grid.flat(x, y)] == pytest.approx(want, abs=1e-15)


def test_a_failed_find_zeroes_one_voxel_and_renormalises(vmap):
    b = VoxelBelief(vmap)
    v = b.map_voxel()
    before = b.probs.copy()
    b.zero(v)
    assert b.prob(v) == 0 and b.probs.sum() == pytest.approx(1.0)
    others = np.ones(vmap.n_voxels, bool)
    others[vmap.flat(*v)] = False
    assert np.allclose(b.probs[others], before[others] / (1 - before[vmap.flat(*v)]))
    only = np.zeros(vmap.n_voxels)
    only[vmap.flat(*v)] = 1.0
    single = VoxelBelief(vmap, only)
    with pytest.raises(BeliefError, match="held all its mass"):
        single.zero(v)
    assert single.prob(v) == 1.0


def test_samples_mass_and_copies(vmap):
    rng = np.random.default_rng(1)
    b = VoxelBelief(vmap, rng.random(vmap.n_voxels))
    draws = [b.sample(rng) for _ in range(2000)]
    assert all(vmap.holdable[k, y, x] for x, y, k in draws)
    top = b.map_voxel()
    assert draws.count(top) / 2000 == pytest.approx(b.prob(top), abs=0.03)
    assert b.mass(np.flatnonzero(vmap.holdable_mask)) == pytest.approx(1.0)
    c = b.copy()
    c.zero(top)
    assert b.prob(top) > 0


def test_bad_priors_and_impossible_observations_are_refused(vmap):
    with pytest.raises(BeliefError, match="one per voxel"):
        VoxelBelief(vmap, np.ones(3))
    with pytest.raises(BeliefError, match="no mass"):
        VoxelBelief(vmap, (~vmap.holdable_mask).astype(float))
    b = VoxelBelief(vmap)
    with pytest.raises(BeliefError, match="zero probability"):
        b.update(np.zeros(vmap.n_voxels))
