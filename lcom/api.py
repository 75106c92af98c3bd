"""lcom's public API: everything a plugin author imports, from one place (docs/plugin_guide.md).

A plugin imports ``from lcom.api import ...`` and nothing else of lcom; ``tests/plugin/test_public_api.py``
fails if a built-in plugin or the example plugin reaches past this module. Each name below is listed
with the contract it stands for; the objects carry the full docstrings (``help(lcom.api.Detector)``).

**Registering** (docs/plugin_guide.md, "Registering")

- ``hookimpl``: the marker for a plugin's hook functions (``lcom_register_detectors``,
  ``lcom_register_planners``, ``lcom_register_environments``).
- ``Register``: the signature of the ``register`` callback each hook receives.
- ``PluginError``: raise it for a plugin that cannot load or registers something invalid.
- ``ModelUnavailable``: raise it when the model or weights a setting names are not here and cannot be fetched.
- ``load_config``: a plugin's YAML config as a dict, to pass as ``register(..., config=...)``.
- ``yaml_default``: a dataclass field whose default is a section (``calibration``) of a YAML file.

**The interfaces** (docs/design.md §1)

- ``Task``: one search: the map, the start pose, the expression(s) and, for scoring only, the target.
- ``Frame``: one look's RGB-D images with their camera(s) and the robot pose.
- ``Detection``: h_L's output: a cell (or none) and a confidence in [0, 1].
- ``Detector``: h_L, ``detect(frame, expression, problem) -> Detection``; optional ``detect_many``.
- ``Planner``: ``plan(belief, pose, problem) -> Action``; ``reset()`` between episodes.
- ``Environment``: ``tasks(n, seed)``, ``reset(task)``, ``render(pose) -> Frame``.
- ``group_tasks``: single-target tasks of one room grouped into tasks of several targets.

**Detectors** (docs/design.md §2)

- ``MaskDetector``: the base for segmenters: ``segment(frame, expression) -> (mask, confidence)``; the
  base projects mask + depth to the cell.
- ``FrameError``: a frame a detector cannot read (wrong shape, no depth).
- ``keep_component``, ``MASK_COMPONENTS``: one connected component of a mask (the highest total score, the
  peak's, or all), so the projected cell is one object's.
- ``BoxDetector``, ``box_mask``, ``Box``: the base for box detectors (``boxes(rgb, expressions)`` -> the best
  box and a confidence each); a box becomes the mask of its pixels at the depth of the object it frames.
- ``mask_to_point``: a mask's depth pixels projected to a world point (the h_L projection).
- ``resolve_device``: a ``device`` setting (``auto`` | ``cpu`` | ``cuda``) as a torch device, refusing ``cuda``
  without a GPU.
- ``PerfectDetector``: the noise-free reference detector (``detector=perfect``).

**The model** (docs/design.md §3-§5)

- ``GridMap``, ``Pose``, ``Direction``, ``MapError``, ``FREE``, ``FURNITURE``, ``WALL``: the occupancy grid
  (cell codes ``FREE`` / ``FURNITURE`` / ``WALL``), poses on it, and the error for a bad map.
- ``Move``, ``Look``, ``Find``, ``MOVES``, ``LOOK``, ``Action``: the action set (``MOVES`` the four Moves,
  ``LOOK`` the one Look).
- ``Camera``, ``Intrinsics``, ``robot_camera_pose``: the pinhole camera and the robot's camera mount.
- ``FanParams``, ``FanTable``: the fan region V (which cells a pose sees) and its precomputed table.
- ``bfs``, ``poses_seeing``: shortest paths on the grid; the poses whose fan holds a cell.
- ``Belief``: the exact belief over cells.
- ``NoiseParams``, ``NoiseModel``, ``Calibration``: g_L (confidence -> noise) and its fitted values.
- ``LCOM``, ``EvidenceModel``: the observation model (the paper's equations, §4) and the evidence model
  (§4b).
- ``EVENTS``, ``EvidenceParams``, ``FIT_COMMAND``: the evidence model's event names, its fitted densities,
  and the command that fits them.
- ``SearchProblem``, ``Rewards``: everything a planner needs (map, fan, observation model, rewards).
- ``VoxelMap``, ``FrustumParams``, ``FrustumTable``, ``Pose3``: search in 3D (docs/design.md §11): the voxel
  map (heights, shelf boards, the voxels that can hold the object), the tilting camera, its visible volume V
  for every pose (x, y, θ, pitch, height).
- ``SearchProblem3D``, ``Rewards3``, ``frustum_params``: the 3D POMDP (V, the voxel LCOM, R, path costs over
  3D poses), its rewards, and the 3D camera of a run's ``fan`` section.
- ``Tilt``, ``Height``, ``Find3``: the 3D actions beside ``Move`` and ``Look``: tilt up/down, stand/crouch,
  Find(X, Y, Z) of a voxel.
- ``VoxelEvidenceModel``: the evidence model (§4b) over voxels: p(z, c | o, r) and its sampler.
- ``Hint``: a prior over cells from the expression (a room, a side).
- ``join_expressions``: several targets' expressions as one line.
- ``CooccurrenceTable``, ``CorrelatedObject``, ``CooccurrenceError``, ``near_mask``: correlated objects'
  co-occurrence prior (docs/design.md §6).

**Training** (docs/plugin_guide.md, "A trainable detector")

- ``shard_paths``, ``manifest``, ``load_split``, ``iter_samples``, ``iter_pooled``: read the detection
  datasets that ``python -m lcom_plugins.environments.household.dataset`` writes.
- ``PHRASINGS``, ``variants``: the training phrasings and an expression's varied wordings.
- ``Paraphrases``, ``load_paraphrases``, ``paraphrase_eligible``: the paraphrase table and which looks a
  paraphrase still identifies.
- ``evaluate_detector``: score a detector on a look dataset (the records that calibration is fitted on).
- ``load_minilm``, ``minilm_encode``, ``hide_triton``: the sentence encoder and a guard for its import.
- ``one_line_errors``: wrap a plugin's command line so that a user error is one line with exit code 2.

**Conformance** (tests of a plugin)

- ``check_detector``, ``check_planner``, ``check_environment``, ``ConformanceError``: the checks every
  component must pass (``tests/`` runs them on each installed plugin).
"""

from lcom.detect.box_detector import Box, BoxDetector, box_mask
from lcom.detect.calibration import evaluate_detector
from lcom.detect.detection_data import iter_pooled, iter_samples, load_split, manifest, shard_paths
from lcom.detect.device import resolve_device
from lcom.detect.mask_detector import MASK_COMPONENTS, FrameError, MaskDetector, keep_component
from lcom.detect.paraphrase import Paraphrases, load_paraphrases, paraphrase_eligible
from lcom.detect.phrasing import PHRASINGS, variants
from lcom.detect.text import hide_triton, load_minilm, minilm_encode
from lcom.model.actions import LOOK, MOVES, Action, Find, Look, Move
from lcom.model.belief import Belief
from lcom.model.camera import Camera, Intrinsics, robot_camera_pose
from lcom.model.correlation import CooccurrenceError, CooccurrenceTable, CorrelatedObject, near_mask
from lcom.model.evidence import EVENTS, FIT_COMMAND, EvidenceParams
from lcom.model.expressions import join_expressions
from lcom.model.fan import FanParams, FanTable
from lcom.model.frustum import FrustumParams, FrustumTable, Pose3
from lcom.model.grid import FREE, FURNITURE, WALL, Direction, GridMap, MapError, Pose
from lcom.model.hints import Hint
from lcom.model.navigation import bfs, poses_seeing
from lcom.model.noise import Calibration, NoiseModel, NoiseParams
from lcom.model.observation_model import LCOM, EvidenceModel
from lcom.model.problem import Rewards, SearchProblem
from lcom.model.problem3d import Find3, Height, Rewards3, SearchProblem3D, Tilt, frustum_params
from lcom.model.projection import mask_to_point
from lcom.model.voxel_observation import VoxelEvidenceModel
from lcom.model.voxels import VoxelMap
from lcom.plugin.hookspecs import Register, hookimpl
from lcom.plugin.host import ModelUnavailable, PluginError, load_config, yaml_default
from lcom.plugin.interfaces import Detection, Detector, Environment, Frame, Planner, Task, group_tasks
from lcom.plugin.reference import PerfectDetector
from lcom.plugin.testing import ConformanceError, check_detector, check_environment, check_planner
from lcom.run.cli import one_line_errors

__all__ = [
    # registering
    "hookimpl", "Register", "PluginError", "ModelUnavailable", "load_config", "yaml_default",
    # the interfaces
    "Task", "Frame", "Detection", "Detector", "Planner", "Environment", "group_tasks",
    # detectors
    "MaskDetector", "FrameError", "keep_component", "MASK_COMPONENTS", "BoxDetector", "box_mask", "Box",
    "mask_to_point", "resolve_device", "PerfectDetector",
    # the model
    "GridMap", "Pose", "Direction", "MapError", "FREE", "FURNITURE", "WALL",
    "Move", "Look", "Find", "MOVES", "LOOK", "Action",
    "Camera", "Intrinsics", "robot_camera_pose", "FanParams", "FanTable", "bfs", "poses_seeing", "Belief",
    "NoiseParams", "NoiseModel", "Calibration", "LCOM", "EvidenceModel", "EVENTS", "EvidenceParams",
    "FIT_COMMAND", "SearchProblem", "Rewards", "Hint", "join_expressions",
    "VoxelMap", "FrustumParams", "FrustumTable", "Pose3", "SearchProblem3D", "Rewards3", "frustum_params",
    "VoxelEvidenceModel",
    "Tilt", "Height", "Find3",
    "CooccurrenceTable", "CorrelatedObject", "CooccurrenceError", "near_mask",
    # training
    "shard_paths", "manifest", "load_split", "iter_samples", "iter_pooled", "PHRASINGS", "variants",
    "Paraphrases", "load_paraphrases", "paraphrase_eligible", "evaluate_detector",
    "load_minilm", "minilm_encode", "hide_triton", "one_line_errors",
    # conformance
    "check_detector", "check_planner", "check_environment", "ConformanceError",
]
