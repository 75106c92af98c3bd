"""The sensor the planner simulates at the end of each LookFrom: (z, c) draws, their tree key and likelihood row.

With ``noise=evidence`` (``problem.evidence`` set) the looks follow the evidence
model of docs/design.md §4b, the same :class:`lcom.model.observation_model.EvidenceModel`
that updates the real belief, so a simulated look moves the simulated belief
exactly as a real one with that (z, c) would. Otherwise they follow the LCOM of §4
at the problem's static planning noise.

Tree branches: a look's child node is keyed by (z, bin of c). The bin is that of
the confidence's log likelihood ratio, ``log p(c | TP) / p(c | FP)`` for a
detection and ``log p(c | MISS) / p(c | TN)`` for a null, cut at ``confidence_bins − 1``
points evenly spaced over [−log 10, log 10]: looks whose confidence says
about the same thing about the target share a node (its belief is the exact
update with the first (z, c) drawn into it).
"""

from __future__ import annotations

import math

import numpy as np

from lcom.api import LCOM, EvidenceModel, Pose

NULL = -1


QUANTILES = 256  # confidence draws per event: c is drawn among the event's 256 quantiles (inverse CDF)


class PlanningSensor:
    """Samples and scores looks for the tree search of one problem.

    Draws follow the model's events (docs/design.md §4b: TP, WP, MISS in view; FP, TN out of view; δ-smoothed
    nulls) with per-pose tables cached for the episode, the confidence from per-event quantile tables; the
    likelihood row of a new node is the core model's own.
    """

    def __init__(self, problem, confidence_bins: int):
        self.problem = problem
        self.grid = problem.grid
        self.fan = problem.fan
        self.delta = float(problem.delta)
        ev = self.params = getattr(problem, "evidence", None)
        self.lcom = LCOM(problem)
        self.evidence = None if ev is None else EvidenceModel(problem, ev, self.lcom)
        b = int(confidence_bins)
        self.edges = np.linspace(-math.log(10.0), math.log(10.0), b - 1) if b > 2 else np.zeros(b - 1)
        noise = problem.planning_noise
        if ev is not None:
            self.sigma, self.tpr, self.wp, self.tnr = float(ev.sigma), float(ev.tpr), float(ev.wrong_place), float(ev.tnr)
            u = (np.arange(QUANTILES) + 0.5) / QUANTILES
            self.c_table = np.stack([_quantiles(ev.densities, e, u) for e in range(5)])
            # [detected?][event, quantile]: the bin of c's likelihood ratio for a null / for a detection
            self.bin_table = np.stack([[[self._bin(null, c) for c in row] for row in self.c_table]
                                       for null in (True, False)])
        else:
            self.sigma, self.tpr, self.wp, self.tnr = float(noise.sigma), float(noise.tpr), 0.0, float(noise.tnr)
            self.c_table = np.zeros((5, 1))
            self.bin_table = np.zeros((2, 5, 1), dtype=np.int64)
        self._poses: dict[int, tuple] = {}
        nb = max(int(self.edges.size) + 1, 1)
        # P(bin | e) for a detection (row 0) and a null (row 1): the share of e's confidence quantiles in each bin
        self.bin_probs = np.zeros((2, 5, nb))
        for flag, null in ((0, 1), (1, 0)):
            for e in range(5):
                self.bin_probs[flag, e] = np.bincount(self.bin_table[null, e], minlength=nb)[:nb]
        self.bin_probs /= self.bin_probs.sum(axis=2, keepdims=True)
        self.n_bins = nb

    def binned_rows(self, pose_index: int):
        """The look from a pose in binned form, for the exact expectation over its outcomes.

        Returns (V, A, out_det, in_null, out_null): for bin k, p(z = V_i, k | o = V_j) = A[k][i, j]
        (η'N, wrong place and δ terms), p(z = V_i, k | o ∉ V) = out_det[k], p(NULL, k | o ∈ V) = in_null[k],
        p(NULL, k | o ∉ V) = out_null[k].
        """
        view, _, cum = self._pose(pose_index)
        nv = view.size
        _, g = self.lcom.gauss(self.fan.pose_of(pose_index), self.sigma)
        d, pd, pn = self.delta, self.bin_probs[0], self.bin_probs[1]
        miss = 1.0 - self.tpr - self.wp
        A = [self.tpr * pd[0, k] * g + (self.wp * pd[1, k] + miss * d * pd[2, k]) / nv for k in range(self.n_bins)]
        out_det = [((1.0 - self.tnr) * pd[3, k] + self.tnr * d * pd[4, k]) / nv for k in range(self.n_bins)]
        in_null = [miss * (1.0 - d) * pn[2, k] for k in range(self.n_bins)]
        out_null = [self.tnr * (1.0 - d) * pn[4, k] for k in range(self.n_bins)]
        return view, A, out_det, in_null, out_null

    def _bin(self, null: bool, c: float) -> int:
        if self.edges.size == 0:
            return 0
        q_tp, _, q_miss, q_fp, q_tn = self.evidence.params.densities.at(float(c))
        num, den = (q_miss, q_tn) if null else (q_tp, q_fp)
        llr = math.log(max(num, 1e-300)) - math.log(max(den, 1e-300))
        return int(np.searchsorted(self.edges, llr))

    def _pose(self, pose_index: int) -> tuple:
        t = self._poses.get(pose_index)
        if t is None:
            view = self.fan.indices[self.fan.indptr[pose_index]:self.fan.indptr[pose_index + 1]]
            where = np.full(self.grid.n_cells, -1, dtype=np.int64)
            where[view] = np.arange(view.size)
            cum = None
            if view.size:
                _, g = self.lcom.gauss(self.fan.pose_of(pose_index), self.sigma)
                cum = np.cumsum(g, axis=0)  # column j: the CDF over V of the TP draw for a target at V[j]
            t = self._poses[pose_index] = (view, where, cum)
        return t

    def sample(self, pose_index: int, target: int, rng: np.random.Generator) -> tuple[int, float, int]:
        """(z as a flat cell or NULL, c, confidence bin) drawn given the target's flat cell."""
        view, where, cum = self._pose(pose_index)
        nv = view.size
        if nv == 0:
            return NULL, float(self.c_table[4, 0]), int(self.bin_table[0, 4, 0])
        j = int(where[target])
        u = rng.random()
        if j >= 0:
            e = 0 if u < self.tpr else (1 if u < self.tpr + self.wp else 2)
        else:
            e = 3 if u < 1.0 - self.tnr else 4
        if e == 0:
            col = cum[:, j]
            z = int(view[min(int(np.searchsorted(col, rng.random() * col[-1], side="right")), nv - 1)])
        elif e in (1, 3) or rng.random() < self.delta:
            z = int(view[int(rng.random() * nv)])
        else:
            z = NULL
        k = int(rng.random() * self.c_table.shape[1])
        return z, float(self.c_table[e, k]), int(self.bin_table[int(z != NULL), e, k])

    def likelihood(self, pose_index: int, z: int, c: float) -> np.ndarray:
        """p(z, c | o, r) (evidence) or p(z | o, r) (static) for every cell o."""
        pose: Pose = self.fan.pose_of(pose_index)
        zc = None if z == NULL else self.grid.unflat(z)
        if self.evidence is not None:
            return self.evidence.likelihood(pose, zc, c)
        return self.lcom.likelihood(pose, zc, self.problem.planning_noise)


def _quantiles(densities, event: int, u: np.ndarray) -> np.ndarray:
    """c at the probabilities u under p(c | event): the inverse CDF of the piecewise-linear density."""
    k, f = densities.knots, densities.table[event]
    fine = np.linspace(k[0], k[-1], 4097)
    pdf = np.interp(fine, k, f)
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (pdf[1:] + pdf[:-1]) * np.diff(fine))])
    return np.interp(u * cdf[-1], cdf, fine)
