"""The search POMDP in 3D (docs/design.md §11): poses r = (x, y, θ, pitch, height), the voxel map, its actions.

Actions and their rewards (:class:`Rewards3`)::

    Move(DIR)      −1   the 2D Move (turn to DIR, step one cell if it is free); pitch and height kept
    Tilt(up|down)  −1   the next (up) or previous (down) of FrustumParams.pitches_deg; at the end: no change
    Crouch, Stand  −2   the next lower / higher of FrustumParams.heights; at the end: no change
    Look           −1   observe V(r) (lcom.model.frustum) with the detector
    Find(X, Y, Z)  +1000 if (X, Y, Z) is the target's voxel, −1000 otherwise (and the 2D Find limit)

Moves, tilts and height changes act on separate parts of the pose, so the cheapest way from r to r'
costs ``d(r, r') = d_2D · |R_move| + |Δpitch| · |R_tilt| + |Δheight| · |R_height|`` (d_2D the fewest
2D Moves, :func:`lcom.model.navigation.bfs`); :func:`path_costs` gives it for every pose at once and
the first action of one cheapest path (Moves first, then tilts, then the height).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lcom.model.actions import Look, Move
from lcom.model.fan import FanParams
from lcom.model.frustum import FrustumParams, FrustumTable, Pose3
from lcom.model.grid import Direction
from lcom.model.navigation import bfs
from lcom.model.noise import NoiseParams
from lcom.model.problem import DELTA, DISCOUNT
from lcom.model.voxel_observation import VoxelLCOM
from lcom.model.voxels import VoxelMap


@dataclass(frozen=True)
class Tilt:
    """Tilt the camera one step up (the next larger pitch) or down (the next smaller)."""

    up: bool

    def __str__(self) -> str:
        return f"Tilt({'up' if self.up else 'down'})"


@dataclass(frozen=True)
class Height:
    """Stand (``up``: the next higher camera height) or crouch (the next lower)."""

    up: bool

    def __str__(self) -> str:
        return "Stand" if self.up else "Crouch"


@dataclass(frozen=True)
class Find3:
    """Declare the target at voxel (x, y, z), z the height level; ends the episode if right."""

    x: int
    y: int
    z: int

    @property
    def voxel(self) -> tuple[int, int, int]:
        return (self.x, self.y, self.z)

    def __str__(self) -> str:
        return f"Find({self.x},{self.y},{self.z})"


Action3 = Move | Tilt | Height | Look | Find3
TILTS = (Tilt(True), Tilt(False))


@dataclass(frozen=True)
class Rewards3:
    """R in 3D: Move and Tilt −1, Crouch/Stand −2, Look −1, Find ±1000."""

    move: float = -1.0
    tilt: float = -1.0
    height: float = -2.0
    look: float = -1.0
    find_success: float = 1000.0
    find_failure: float = -1000.0

    def __post_init__(self) -> None:
        if max(self.move, self.tilt, self.height, self.look, self.find_failure) > 0 or self.find_success <= 0:
            raise ValueError(f"3D rewards need costs <= 0 and find_success > 0, got {self}")


def frustum_params(fan: FanParams) -> FrustumParams:
    """The 3D camera of a run whose ``fan`` section is ``fan``: its field of view across (``fov_deg``, below
    180° for a pinhole camera) and ranges; the vertical field, pitches and heights are FrustumParams'."""
    if not fan.fov_deg < 180:
        raise ValueError(f"fan.fov_deg={fan.fov_deg} is a pinhole camera's field of view in 3D only below 180; "
                         "give fan.fov_deg < 180 with env.dims=3")
    return FrustumParams(hfov_deg=float(fan.fov_deg), min_range=float(fan.min_range), max_range=float(fan.max_range))


@dataclass(eq=False)
class SearchProblem3D:
    """The voxel map, V(r) for every 3D pose, the voxel LCOM, the planning sensor, R and γ.

    ``table`` is the :class:`FrustumTable` (its params give the pitches and heights the pose indexes);
    ``lcom`` the :class:`VoxelLCOM` the belief and a simulated sensor share (one normaliser cache).
    """

    table: FrustumTable
    planning_noise: NoiseParams
    rewards: Rewards3 = field(default_factory=Rewards3)
    discount: float = DISCOUNT
    delta: float = DELTA
    repeat_looks_informative: bool = True
    lcom: VoxelLCOM = field(init=False)

    def __post_init__(self) -> None:
        self.lcom = VoxelLCOM(self.table, self.delta)

    @property
    def vmap(self) -> VoxelMap:
        return self.table.vmap

    @property
    def grid(self):
        return self.table.vmap.grid

    def view(self, pose: Pose3) -> np.ndarray:
        """Flat voxel indices of V(pose)."""
        return self.table.voxels(pose)

    def start_pose(self, pose2d) -> Pose3:
        """A search's first 3D pose: the 2D start, the pitch nearest level, the highest camera (standing)."""
        pitches = self.table.params.pitches_deg
        level = min(range(len(pitches)), key=lambda i: abs(pitches[i]))
        heights = self.table.params.heights
        return Pose3(pose2d.x, pose2d.y, pose2d.theta, level, max(range(len(heights)), key=heights.__getitem__))

    def step(self, pose: Pose3, action) -> Pose3:
        """T: the pose after ``action`` (a Move through the grid, a Tilt or Height step clipped at the ends)."""
        pose = self.table.check_pose(pose)
        if isinstance(action, Move):
            p2 = self.grid.move(pose.pose2d, int(Direction(action.direction)))
            return Pose3(p2.x, p2.y, p2.theta, pose.pitch, pose.height)
        if isinstance(action, Tilt):
            return pose._replace(pitch=self._neighbour(self.table.params.pitches_deg, pose.pitch, action.up))
        if isinstance(action, Height):
            return pose._replace(height=self._neighbour(self.table.params.heights, pose.height, action.up))
        return pose

    @staticmethod
    def _neighbour(values: tuple[float, ...], i: int, up: bool) -> int:
        """The index of the next larger (up) or smaller value than ``values[i]``; ``i`` at the end."""
        cur = values[i]
        if up:
            bigger = [j for j, v in enumerate(values) if v > cur]
            return min(bigger, key=values.__getitem__) if bigger else i
        smaller = [j for j, v in enumerate(values) if v < cur]
        return max(smaller, key=values.__getitem__) if smaller else i

    def _ranks(self, values: tuple[float, ...]) -> np.ndarray:
        """Each index's rank by value (steps of Tilt/Height between two indices are their rank difference)."""
        order = np.argsort(values, kind="stable")
        ranks = np.empty(len(values), dtype=np.int64)
        ranks[order] = np.arange(len(values))
        return ranks

    def path_costs(self, start: Pose3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Over every pose index of ``table``: (cost, actions, first) of one cheapest path from ``start``.

        cost = d_2D·|R_move| + |Δpitch|·|R_tilt| + |Δheight|·|R_height| (inf where unreachable), actions its
        number of actions (−1 unreachable), first the first action's code: 0..3 Move(dir), 4 Tilt(up),
        5 Tilt(down), 6 Stand, 7 Crouch, −1 for ``start`` itself and unreachable poses.
        """
        start = self.table.check_pose(start)
        t, r = self.table, self.rewards
        n = self.vmap.n_cells
        dist, first2 = bfs(self.grid, start.pose2d)
        d2 = dist.reshape(n, 4).T.astype(np.float64)  # [θ, cell]
        f2 = first2.reshape(n, 4).T
        pr, hr = self._ranks(t.params.pitches_deg), self._ranks(t.params.heights)
        dp = pr - pr[start.pitch]  # [pitch]: > 0 up
        dh = hr - hr[start.height]  # [height]: > 0 stand
        shape = (t.n_heights, 4, t.n_pitches, n)
        d2b = np.broadcast_to(d2[None, :, None, :], shape)
        steps = d2b + np.abs(dp)[None, None, :, None] + np.abs(dh)[:, None, None, None]
        cost = (d2b * abs(r.move) + np.abs(dp)[None, None, :, None] * abs(r.tilt)
                + np.abs(dh)[:, None, None, None] * abs(r.height))
        first = np.full(shape, -1, dtype=np.int64)
        first[:] = np.where(dh > 0, 6, np.where(dh < 0, 7, -1))[:, None, None, None]
        tilt = np.where(dp > 0, 4, np.where(dp < 0, 5, -1))[None, None, :, None]
        first = np.where(np.broadcast_to(tilt, shape) >= 0, np.broadcast_to(tilt, shape), first)
        first = np.where(f2[None, :, None, :] >= 0, np.broadcast_to(f2[None, :, None, :], shape), first)
        unreachable = np.broadcast_to((dist.reshape(n, 4).T < 0)[None, :, None, :], shape)
        cost = np.where(unreachable, np.inf, cost).ravel()
        steps = np.where(unreachable, -1, steps).astype(np.int64).ravel()
        first = np.where(unreachable, -1, first).ravel()
        return cost, steps, first

    @staticmethod
    def action_of(code: int):
        """The action of a ``first`` code of :meth:`path_costs`."""
        if 0 <= code < 4:
            return Move(int(code))
        return {4: Tilt(True), 5: Tilt(False), 6: Height(True), 7: Height(False)}.get(int(code), Look())

    def poses_seeing(self, voxel: tuple[int, int, int]) -> np.ndarray:
        """Pose indices whose V contains ``voxel``."""
        t = self.table
        hits = np.flatnonzero(t.indices == self.vmap.flat(*voxel))
        return np.searchsorted(t.indptr, hits, side="right") - 1

    def lower_bound(self, start: Pose3, voxel: tuple[int, int, int]) -> int:
        """SPL_geo's l_i in 3D: the fewest Moves, tilts and height changes to a pose whose V holds ``voxel``,
        + Look + Find; −1 if no reachable pose sees it."""
        _, steps, _ = self.path_costs(start)
        d = steps[self.poses_seeing(voxel)]
        d = d[d >= 0]
        return int(d.min()) + 2 if d.size else -1
