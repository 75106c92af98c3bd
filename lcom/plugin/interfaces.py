"""The interfaces every plugin implements: environments, detectors (h_L), planners.

The core owns the POMDP (grid, fan region V, LCOM, belief); plugins supply the
world (an :class:`Environment`), the language-conditioned observation mapper
h_L (a :class:`Detector`) and the decision maker (a :class:`Planner`). Each
plugin class is constructed from its Hydra config section (the keys other
than ``name`` become keyword arguments), so constructors take plain values.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, ClassVar, Sequence

import numpy as np

from lcom.model.camera import Camera
from lcom.model.expressions import join_expressions
from lcom.model.grid import GridMap, Pose

if TYPE_CHECKING:  # pragma: no cover
    from lcom.model.actions import Action
    from lcom.model.belief import Belief
    from lcom.model.noise import Calibration
    from lcom.model.problem import SearchProblem

Cell = tuple[int, int]


# ----------------------------------------------------------------------- data
@dataclass(frozen=True)
class Task:
    """One search episode's specification: where, what, from where.

    ``target_cell`` is ground truth: the runner uses it to score Find and the
    simulated/perfect sensors may read it; image detectors never see it.
    A task with several targets (docs/design.md §9) lists its (expression,
    cell) pairs in ``targets``, in distinct cells; ``language`` is then the
    sentence naming them all and ``target_cell`` the first target's cell.
    """

    task_id: str
    grid: GridMap
    start: Pose
    target_cell: Cell
    language: str
    scene: Any = None  # environment-specific handle (scene description, file path, ...)
    info: dict = field(default_factory=dict)
    targets: tuple = ()  # ((expression, cell), ...) for N ≥ 2 targets; empty: the one (language, target_cell)

    @property
    def pairs(self) -> tuple:
        """The (expression, cell) of every target: ``targets``, or the one (language, target_cell)."""
        return tuple(self.targets) if self.targets else ((self.language, self.target_cell),)


@dataclass(frozen=True)
class Frame:
    """What the robot's sensor returns at one Look from ``pose``.

    Image environments fill rgb (H×W×3 uint8), depth (float32 metres, z-depth)
    and camera. Depth from the RGB camera is H×W; from a separate depth camera
    (a robot's, with its own resolution, field of view and mounting) it comes
    with ``depth_camera`` and is registered into the RGB image before
    projection (:func:`lcom.model.registration.register_depth`); pixels without a
    measurement (0, NaN) are ignored. ``segmentation`` (H×W int32 instance ids, −1 background) and
    ``target_id`` are ground truth for training and debugging only.
    ``target_cell`` is privileged ground truth for simulated sensors; in a search in 3D
    (docs/design.md §11) ``target_voxel`` is the target's voxel (x, y, k) too.
    """

    pose: Pose
    rgb: np.ndarray | None = None
    depth: np.ndarray | None = None
    camera: Camera | None = None
    depth_camera: Camera | None = None  # None: the depth is the RGB camera's (same pixels)
    segmentation: np.ndarray | None = None
    target_id: int | None = None
    target_cell: Cell | None = None
    target_voxel: tuple[int, int, int] | None = None


@dataclass(frozen=True)
class Detection:
    """Output of h_L: z (a cell of V, or None for NULL) and the confidence c.

    In a search in 3D (docs/design.md §11) ``cell`` is a voxel (x, y, k) of the visible volume V.

    ``confidence`` is reported for every look, nulls included (docs/design.md §6);
    g_L decides how a null's confidence is used.
    """

    cell: Cell | None
    confidence: float
    mask: np.ndarray | None = None
    info: dict = field(default_factory=dict)


# ----------------------------------------------------------------- plugins
class Environment(abc.ABC):
    """A source of search tasks and the sensor that renders them.

    The core moves the robot with the grid's deterministic T (Move: turn, then
    step if free); an environment renders a :class:`Frame` for a pose. A real
    robot overrides :meth:`move` to drive, and returns the pose it reached.
    """

    #: True if frames carry rgb/depth/camera (image detectors need them).
    renders_images: bool = False

    @abc.abstractmethod
    def tasks(self, n: int | None, seed: int) -> Sequence[Task]:
        """The task suite: ``n`` tasks (None = the whole suite), fixed by ``seed``."""

    @abc.abstractmethod
    def reset(self, task: Task) -> None:
        """Prepare to render ``task``'s scene (load or build it)."""

    @abc.abstractmethod
    def observe(self, pose: Pose) -> Frame:
        """Render the sensor at ``pose`` in the current task's scene."""

    def move(self, task: Task, pose: Pose, direction: int) -> Pose:
        """Execute Move(direction) from ``pose``; the default is the grid's T."""
        return task.grid.move(pose, direction)

    def hints(self, task: Task) -> list:
        """Spatial-language hints for ``task`` (:class:`lcom.model.hints.Hint`), e.g. "it is in the kitchen"."""
        return []

    def correlation_prior(self, task: Task, confidence: float):
        """b₀ from what stands near the target (``hint=correlation``, :mod:`lcom.model.correlation`), a
        probability per cell of ``task.grid``; None where the environment has no such statistics."""
        return None

    def close(self) -> None:
        """Release renderer resources."""


class Detector(abc.ABC):
    """h_L: (image ω, language L) → (z, c). See docs/design.md §6.

    ``problem.view(frame.pose)`` is the fan region V of the pose the look was
    taken from (flat cell indices); a detector's z must be a cell of V or
    None. Image detectors subclass :class:`lcom.detect.mask_detector.MaskDetector`.
    """

    #: True if the detector needs rgb/depth frames.
    needs_images: bool = True
    #: True if looking twice from one pose gives independent samples (a simulated
    #: sensor); False for a deterministic detector in a static scene, whose
    #: second look repeats the first (``repeat_looks: auto`` then skips it).
    independent_repeats: bool = False

    #: Optional: ``train_from_config(train_cfg, out_dir) -> str`` as a static method makes the
    #: detector trainable with ``python -m lcom.train detector=<name>`` (its options in
    #: the ``train_config`` the plugin registers, a dataclass or a dict); it returns the model's path.
    train_from_config: ClassVar[Callable[[Any, str], str] | None] = None

    def reset(self, task: Task, seed: int) -> None:
        """Called at the start of each episode. Seed per-instance RNGs here."""

    def set_calibration(self, calibration: Calibration) -> None:
        """Told the run's g_L calibration (the detector config's ``calibration``) once, before the first episode.

        Optional: a detector that generates its confidence from the calibration (the
        simulated sensor) overrides it; image detectors ignore it.
        """

    @abc.abstractmethod
    def detect(self, frame: Frame, language: str, problem: SearchProblem) -> Detection:
        """Return the detection for ``language`` in ``frame``."""

    def detect_many(self, frame: Frame, expressions: Sequence[str], problem: SearchProblem) -> list[Detection]:
        """One detection per expression in one frame, in order: a Look of several targets (docs/design.md §9).

        Equal to ``[self.detect(frame, e, problem) for e in expressions]``, which this default is; a
        detector that shares the image's work across expressions (one encoding, one matrix product)
        overrides it. Image detectors get the one frame; its ``target_cell`` is no one target's.
        """
        return [self.detect(frame, e, problem) for e in expressions]


class Planner(abc.ABC):
    """Chooses Move(dir) | Look | Find(x, y) from the belief.

    Plans with the problem's fixed planning sensor model (static noise), as
    the paper does; the LCOM is only used by the core's belief update.
    """

    #: The most targets it plans for at once: with more, ``plan`` gets a
    #: :class:`lcom.model.factored.FactoredBelief`; a planner of one target is
    #: driven one target after another (docs/design.md §9).
    max_targets: ClassVar[int] = 1

    def reset(self, problem: SearchProblem, seed: int) -> None:
        """Called at the start of each episode with a fresh per-episode seed."""
        self.problem = problem

    @abc.abstractmethod
    def plan(self, belief: Belief, pose: Pose) -> Action:
        """Return the next action: :class:`lcom.model.actions.Move`, ``Look`` or ``Find``."""

    def update(self, action: Action, detection: Detection | None, belief: Belief, pose: Pose) -> None:
        """Told what happened after executing ``action`` (for tree reuse)."""


def group_tasks(tasks: Sequence[Task], targets: int) -> list[Task]:
    """One-target tasks grouped into tasks of ``targets`` objects (docs/design.md §9).

    ``targets`` consecutive tasks of one scene (the same ``scene`` object, or the same map when there
    is none), with distinct target cells, make one task that starts where the first of them starts;
    a scene's leftover tasks (fewer than ``targets``) are dropped.
    """
    groups: list[list[Task]] = []
    for t in tasks:
        g = groups[-1] if groups else None
        same = g is not None and len(g) < targets and (
            (t.scene is not None and t.scene is g[0].scene) or
            (t.scene is None and np.array_equal(t.grid.cells, g[0].grid.cells)))
        if same and tuple(t.target_cell) in {tuple(x.target_cell) for x in g}:
            continue  # an object in a cell another target holds: not a task of distinct cells
        if same:
            g.append(t)
        else:
            groups.append([t])
    out = []
    for g in groups:
        if len(g) < targets:
            continue
        first = g[0]
        pairs = tuple((t.language, tuple(t.target_cell)) for t in g)
        out.append(Task(f"{first.task_id}-n{targets}", first.grid, first.start, tuple(first.target_cell),
                        join_expressions([e for e, _ in pairs]), scene=first.scene,
                        info={**first.info, "targets": [t.info for t in g]}, targets=pairs))
    return out
