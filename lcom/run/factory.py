"""A search assembled from a composed config: the one place that turns ``cfg`` into its parts.

Every command that searches, or replays a search, builds its parts here:
``python -m lcom`` (:func:`lcom.run.app.run`), a robot's agent
(:func:`lcom.run.app.agent_from_config`), ``python -m lcom.replay`` of
recordings and of ROS 2 bags, and ``python -m lcom.pictures``. Each part is
wired in one way only:

* g_L (docs/design.md §5) is the detector section's ``calibration`` read in
  the mode ``cfg.noise`` chooses (``auto``: the evidence model of §4b where the
  detector has fitted densities, else the paper's dynamic_both); the detector
  is handed the *same* :class:`~lcom.model.noise.Calibration` once, through
  ``Detector.set_calibration`` (a simulated sensor draws its confidences from it);
* the :class:`~lcom.model.problem.SearchProblem` of §2: M, V(r) from
  ``cfg.fan`` (or the fan a recording was made with), the planning sensor =
  g_L's static values, R = ``cfg.rewards``, γ = ``cfg.discount``,
  δ = ``cfg.delta``, whether a repeated look informs *this* detector
  (``cfg.repeat_looks``), and the evidence model when g_L has one;
* the planner from its section, the episode limits from ``cfg.limits``, and
  b₀ from the environment's hints trusted with ``cfg.hint_confidence``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from lcom.model.fan import FanParams, FanTable
from lcom.model.hints import hint_prior
from lcom.model.noise import Calibration, NoiseModel
from lcom.model.problem import Rewards, SearchProblem
from lcom.plugin.host import build, get_plugin_host
from lcom.plugin.interfaces import Environment
from lcom.plugin.reference import PERFECT_NOISE, PerfectDetector
from lcom.run.config import detector_calibration
from lcom.run.episode import Limits, repeats_informative

if TYPE_CHECKING:
    from omegaconf import DictConfig


class ConfigError(ValueError):
    """A configuration that cannot run, with what to change."""


def _container(node, resolve: bool = False):
    """A config node as plain dicts and lists (omegaconf is imported when a config is read, not with this module)."""
    from omegaconf import OmegaConf

    return OmegaConf.to_container(node, resolve=resolve)


def section(cfg: DictConfig, key: str) -> tuple[str, dict]:
    """A plugin section's registry name and its other keys (resolved): the plugin's keyword options."""
    sec = cfg.get(key)
    if sec is None or "name" not in sec:
        raise ConfigError(f"config has no {key}.name; choose one with {key}=<name> (see `python -m lcom plugins`)")
    d = _container(sec, resolve=True)
    assert isinstance(d, dict)
    return str(d.pop("name")), d


def noise_model(cfg: DictConfig, det_name: str, det_kw: dict) -> NoiseModel:
    """g_L (or the evidence model) of a run: the detector's calibration and ``cfg.noise``.

    Pops ``calibration`` from ``det_kw`` (the core reads it; the plugin does not get it).
    """
    cal_cfg = det_kw.pop("calibration", None)
    if det_kw.get("profile") is not None:
        # a sensor that imitates another detector (detector=simulated detector.profile=vild) uses that
        # detector's fitted calibration, evidence densities included, for g_L and for its own draws

        cal_cfg = detector_calibration(str(det_kw["profile"]))
    if cal_cfg is None:
        raise ConfigError(
            f"detector {det_name!r} has no calibration section; add calibration: {{static: {{sigma, tpr, tnr}}, "
            "threshold, high, low}} to its config (measure it with python -m lcom.stats)"
        )
    calibration = Calibration.from_config(cal_cfg, det_name)
    mode = str(cfg.noise.mode)
    if mode == "auto":  # the evidence model where the detector has fitted densities, else the paper's g_L
        mode = "evidence" if calibration.evidence is not None else "dynamic_both"
    return NoiseModel(calibration, mode, cfg.noise.null_policy, det_name)


def search_problem(cfg: DictConfig, grid, noise: NoiseModel, detector, fan: FanTable | None = None) -> SearchProblem:
    """The search POMDP (docs/design.md §2) of ``grid`` under ``cfg``, for ``detector`` seen through ``noise``.

    ``fan``: V(r) already tabled for ``grid`` (a run reuses one per map; a
    replay passes the recording's own), else built from ``cfg.fan``.
    ``detector`` may be the detector's class: ``repeats_informative`` reads a
    class attribute.
    """
    if fan is None:
        fan = FanTable(grid, FanParams(**_container(cfg.fan, resolve=True)))
    return SearchProblem(grid, fan, noise.planning_params, Rewards(**_container(cfg.rewards)),
                         float(cfg.discount), float(cfg.delta), repeats_informative(detector, str(cfg.repeat_looks)),
                         noise.evidence)


def perfect_reference() -> tuple[PerfectDetector, NoiseModel]:
    """SPL's reference searcher (docs/design.md §7): the perfect sensor and its static g_L."""
    return PerfectDetector(), NoiseModel(Calibration(PERFECT_NOISE, 0.0), "static")


@dataclass
class Search:
    """The parts :func:`build_search` made from one config (those not asked for are None)."""

    cfg: DictConfig
    noise: NoiseModel
    detector_name: str
    detector_options: dict  # the detector section less ``name`` and ``calibration``
    detector_class: Any  # the registered factory (class attributes: needs_images, independent_repeats)
    detector: Any = None
    planner_name: str | None = None
    planner: Any = None
    env_name: str | None = None
    env: Any = None
    limits: Limits = field(default_factory=Limits)
    _fans: dict = field(default_factory=dict, repr=False)

    def fan(self, grid) -> FanTable:
        """V(r) of ``grid`` from ``cfg.fan``, tabled once per map (a suite's tasks share their maps)."""
        table = self._fans.get(grid)
        if table is None:
            table = self._fans[grid] = FanTable(grid, FanParams(**_container(self.cfg.fan, resolve=True)))
        return table

    @property
    def detector_label(self) -> str:
        """The detector as runs are labelled: ``simulated:vild`` for a sensor imitating vild (reports group by it)."""
        profile = self.detector_options.get("profile")
        return f"{self.detector_name}:{profile}" if profile is not None else self.detector_name

    def problem(self, grid, fan: FanTable | None = None, *, detector=None, noise: NoiseModel | None = None
                ) -> SearchProblem:
        """:func:`search_problem` for this search's detector and g_L, or for another pair (SPL's reference).

        ``fan``: the table to use (a recording's own fan), else :meth:`fan` of ``grid``.
        """
        det = detector if detector is not None else (self.detector if self.detector is not None
                                                     else self.detector_class)
        return search_problem(self.cfg, grid, noise or self.noise, det, fan if fan is not None else self.fan(grid))

    def hints(self, task) -> tuple[list, Any]:
        """The environment's hints for ``task`` and the initial belief b₀ they give (None: uniform)."""
        confidence = float(self.cfg.hint_confidence)
        if confidence > 0 and self.cfg.get("hint", "room") == "correlation":
            prior = self.env.correlation_prior(task, confidence)
            if prior is None:
                raise ValueError(f"env={self.env_name} gives no correlation prior for task {task.task_id!r} "
                                 "(its target's category is not known); use hint=room for it")
            return [], prior
        hints = self.env.hints(task) if confidence > 0 else []
        return hints, (hint_prior(task.grid, hints, confidence) if hints else None)

    def correlated(self, task):
        """The correlated object searched for beside ``task``'s target (``cfg.correlated``, docs/design.md §10),
        a :class:`lcom.model.correlation.CorrelatedObject`; None with ``correlated=none`` or where the
        environment knows no correlated object for this target."""
        choice = str(self.cfg.get("correlated", "none"))
        return None if choice == "none" else self.env.correlated_object(task, choice)


def build_search(cfg: DictConfig, *, env: bool = False, detector: bool = True, planner: bool = True) -> Search:
    """The parts of a search from a composed config: g_L always; the environment, detector and planner on request.

    Checked before anything heavy is built (weights, renderers): every section
    names a registered plugin, the calibration reads, the limits are valid, and
    a detector that needs RGB-D images gets an environment that renders them.
    """
    host = get_plugin_host()
    env_name, env_kw = section(cfg, "env") if env else (None, None)
    det_name, det_kw = section(cfg, "detector")
    plan_name, plan_kw = section(cfg, "planner") if planner else (None, None)
    env_reg = host.environments.get(env_name) if env else None
    det_reg = host.detectors.get(det_name)
    plan_reg = host.planners.get(plan_name) if planner else None
    noise = noise_model(cfg, det_name, det_kw)  # takes the calibration out of det_kw
    limits = Limits(**_container(cfg.limits))
    if env_reg is not None and detector and getattr(det_reg.factory, "needs_images", False) \
            and not getattr(env_reg.factory, "renders_images", False):
        raise ConfigError(
            f"detector {det_name!r} needs RGB-D images but env {env_name!r} renders none; "
            "use env=household, or detector=simulated / detector=perfect"
        )
    if env_reg is not None and cfg.get("hint", "room") == "correlation" \
            and getattr(env_reg.factory, "correlation_prior", None) is Environment.correlation_prior:
        raise ConfigError(f"env={env_name} has no correlation statistics: hint=correlation needs an environment "
                          "that implements correlation_prior (env=household), or use hint=room")
    correlated = str(cfg.get("correlated", "none"))
    if env_reg is not None and correlated != "none" and not callable(getattr(env_reg.factory, "correlated_object", None)):
        raise ConfigError(f"env={env_name} has no object co-occurrence statistics: correlated={correlated} needs "
                          "env=household, or use correlated=none")
    search = Search(cfg, noise, det_name, det_kw, det_reg.factory, planner_name=plan_name, env_name=env_name,
                    limits=limits)
    if env_reg is not None:
        search.env = build(env_reg, env_kw)
        if correlated not in ("none", "auto") and correlated not in search.env.correlated_categories():
            raise ConfigError(f"correlated={correlated} is not a category of env={env_name}'s co-occurrence table; "
                              f"give auto, none or one of {', '.join(search.env.correlated_categories())}")
    if detector:
        search.detector = build(det_reg, dict(det_kw))
        if callable(getattr(search.detector, "set_calibration", None)):  # Detector.set_calibration: an optional extension
            search.detector.set_calibration(noise.calibration)
    if plan_reg is not None:
        search.planner = build(plan_reg, plan_kw)
    return search
