"""lcom.model.factored.FactoredBelief: one exact belief per target (docs/design.md §9), checked by hand on small maps."""

import numpy as np
import pytest

from lcom.model.belief import Belief, BeliefError
from lcom.model.factored import FactoredBelief
from lcom.plugin.testing import small_problem


def _beliefs(n, seed=0):
    grid = small_problem().grid
    rng = np.random.default_rng(seed)
    return grid, [Belief(grid, rng.random(grid.n_cells) * grid.candidate_mask) for _ in range(n)]


def test_an_empty_factored_belief_is_refused():
    with pytest.raises(BeliefError, match="needs at least one target's belief"):
        FactoredBelief([])


def test_mass_is_the_sum_of_the_unfound_beliefs_and_probs_their_mean():
    grid, bs = _beliefs(3)
    f = FactoredBelief(bs)
    np.testing.assert_allclose(f.mass(), bs[0].probs + bs[1].probs + bs[2].probs)
    cell = grid.unflat(int(np.argmax(bs[1].probs)))
    f.mark_found(1, cell)
    np.testing.assert_allclose(f.mass(), f.beliefs[0].probs + f.beliefs[2].probs)
    np.testing.assert_allclose(f.probs, f.mass() / 2)
    assert not f.probs.flags.writeable
    f.mark_found(0, grid.unflat(int(np.argmax(f.beliefs[0].probs))))
    f.mark_found(2, grid.unflat(int(np.argmax(f.beliefs[2].probs))))
    assert f.done and f.mass().shape == (grid.n_cells,) and not f.mass().any() and f.entropy() == 0.0
    with pytest.raises(BeliefError, match="every target is found"):
        f.owner(cell)
    with pytest.raises(BeliefError, match="every target is found"):
        f.best()


def test_a_found_target_zeroes_its_cell_in_the_others_and_entropy_sums_the_unfound():
    grid, bs = _beliefs(2, seed=1)
    f = FactoredBelief(bs)
    h1 = bs[1].entropy()
    cell = grid.unflat(int(np.argmax(bs[0].probs)))
    assert f.beliefs[1].prob(cell) > 0
    f.mark_found(0, cell)
    assert f.unfound() == [1] and f.beliefs[1].prob(cell) == 0.0
    assert f.entropy() == pytest.approx(f.beliefs[1].entropy()) and f.entropy() != pytest.approx(h1)


def test_a_belief_contradicted_by_a_find_starts_afresh_without_the_found_cells_and_keeps_its_looks():
    grid = small_problem().grid
    cand = np.flatnonzero(grid.candidate_mask)
    a, b = grid.unflat(int(cand[0])), grid.unflat(int(cand[1]))
    only_a = np.zeros(grid.n_cells)
    only_a[grid.flat(*a)] = 1.0
    f = FactoredBelief([Belief(grid), Belief(grid), Belief(grid, only_a)])
    f.beliefs[2].looked = {(1, 1, 0): 2}
    f.mark_found(1, b)
    f.mark_found(0, a)  # b_2 held all its mass at a
    fresh = grid.candidate_mask.astype(float)
    fresh[[grid.flat(*a), grid.flat(*b)]] = 0.0
    np.testing.assert_allclose(f.beliefs[2].probs, fresh / fresh.sum())
    assert f.beliefs[2].looked == {(1, 1, 0): 2}


def test_owner_and_best_pick_the_most_likely_unfound_target_lowest_index_on_ties():
    grid, bs = _beliefs(3, seed=2)
    f = FactoredBelief(bs)
    cell = grid.unflat(int(np.flatnonzero(grid.candidate_mask)[5]))
    k = grid.flat(*cell)
    assert f.owner(cell) == int(np.argmax([b.probs[k] for b in bs]))
    i, where, p = f.best()
    tops = [b.probs.max() for b in bs]
    assert i == int(np.argmax(tops)) and p == pytest.approx(max(tops)) and where == grid.unflat(int(np.argmax(bs[i].probs)))
    same = FactoredBelief([Belief(grid), Belief(grid)])
    assert same.owner(cell) == 0 and same.best()[0] == 0


def test_a_copy_is_independent_and_keeps_what_was_found_and_looked():
    grid, bs = _beliefs(2, seed=3)
    f = FactoredBelief(bs)
    cell = grid.unflat(int(np.argmax(bs[0].probs)))
    f.mark_found(0, cell)
    f.looked[(2, 2, 1)] = 1
    g = f.copy()
    assert g.found == [True, False] and g.looked == {(2, 2, 1): 1} and g._found_cells == [cell]
    np.testing.assert_array_equal(g.beliefs[1].probs, f.beliefs[1].probs)
    g.zero(1, grid.unflat(int(np.argmax(g.beliefs[1].probs))))
    g.looked[(3, 3, 0)] = 1
    g.found[1] = True
    assert f.found == [True, False] and (3, 3, 0) not in f.looked
    assert not np.array_equal(g.beliefs[1].probs, f.beliefs[1].probs)
