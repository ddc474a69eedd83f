"""Structured-config schemas: the shape of every config a run accepts.

The plugin groups (``simulator``, ``extractor``, ``controller``, ``strategy``, ``estimator``,
``perturbation``)
hold a ``name`` and the plugin's own keys; those are validated against the schema the plugin
registered (:meth:`framework.registry.Registry.settings`). Everything else is validated here, before
anything runs: a wrong type or an unknown key is one clear line.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass, field
from typing import Any

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import InterpolationResolutionError, OmegaConfBaseException

from framework.criteria import CriteriaSettings
from framework.errors import ConfigError, check_bools, check_range
from framework.graph import METHODS
from framework.matching import MatcherSettings
from framework.recovery import RecoveryRule
from framework.stop import StopRule


@dataclass
class TeachConfig:
    """Teach-in: the probe motions about each reference view that estimate the moments'
    interaction matrix and triangulate the keypoints' depths (fractions of the working
    distance, degrees)."""

    probe_translation: float = 0.04
    probe_rotation_deg: float = 3.0

    def check(self) -> None:
        for name in ("probe_translation", "probe_rotation_deg"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"teach.{name}: {value:g}; allowed: a finite number > 0")


@dataclass
class MomentsConfig:
    """The moments of eq. 1-3 over a matched set."""

    #: f_alpha/f_beta are O(n^2): larger matched sets are subsampled to this many features.
    max_points: int = 200


@dataclass
class TaskConfig:
    """Where the camera starts and which reference view it must reach.

    ``goal`` and ``start`` take reference-view ids or named poses of the scene. Without a
    ``start``, the camera starts at the goal displaced by ``perturb_translation`` (fraction of
    the working distance) and ``perturb_rotation_deg`` in random directions drawn from
    ``seed``.

    With ``pairs`` > 0 the task is instead pair number ``pair`` of ``pairs`` random
    (start, goal) pairs of distinct reference views drawn from ``pair_seed``
    (:func:`framework.tasks.random_pair`); ``start`` and ``goal`` are then ignored. A ``pair``
    other than 0 needs ``pairs``.
    """

    goal: str = "lat+30_lon+015"
    start: str = ""
    perturb_translation: float = 0.1
    perturb_rotation_deg: float = 10.0
    pairs: int = 0
    pair: int = 0
    pair_seed: int = 0


@dataclass
class GraphConfig:
    """The view graph (section III-C.1)."""

    #: an edge joins two views sharing at least this many features
    min_shared: int = 5
    #: which pairs of views are voted on: all_pairs, every pair (O(n^2) matchings); flann,
    #: each view's ``shortlist`` partners of most votes of one descriptor index over all
    #: views (framework/view_index.py), as image retrieval shortlists; auto, all_pairs up to
    #: framework.graph.INDEX_PAIRS pairs (seconds of votes), flann beyond
    index: str = "auto"
    #: flann: nearest descriptors each descriptor asks the index for (more: fewer edges missed
    #: on dense grids of views, where one feature is seen by many views, but a slower index)
    neighbours: int = 32
    #: flann: each view's this many partners of most index votes go on to the exact vote (a
    #: pair stays when either view shortlists it); 0: every pair with ``min_shared`` votes
    shortlist: int = 64
    #: RANSAC, f and c only for each view's this many partners of most votes (matches past
    #: the descriptor stages and the orientation and scale vote; framework/graph.py), so that
    #: the verification grows with the views, not the pairs; 0: every pair with enough votes
    strongest: int = 32
    #: a match counts toward an edge only when its reference keypoint, carried by its taught
    #: depth and the two views' known poses, lands within this many pixels of the keypoint it
    #: matched (framework.graph.TaughtGeometry: repeated texture makes matches the epipolar
    #: geometry accepts and the depths do not); 0: off, the paper's image-only count
    reprojection_px: float = 0.0
    #: an overlap whose matches the taught geometry puts a median of more than this many
    #: pixels off is no edge: repeated texture, not a shared part of the scene (true overlaps
    #: lie within a few pixels; framework.graph.ViewGraph); 0: off, the paper's edges
    alias_px: float = 50.0


@dataclass
class NavigationConfig:
    """Rules of the navigation beyond the paper, for every strategy (both off: the paper)."""

    #: going back when a transition fails (framework/recovery.py)
    recovery: RecoveryRule = field(default_factory=RecoveryRule)
    #: a transition that arrives (settles) sets its view-graph edge's cost to the iterations
    #: it took, and the graph re-plans: later plans of the run use what was seen
    learn_costs: bool = True
    #: a view is a candidate online only when the estimator gives its transition at least
    #: this probability of converging (the view graph's edges keep every transition the
    #: estimator does not rule out, at its expected cost); 0: the paper (matches only)
    min_success: float = 0.5
    #: a strategy matches at most this many views around the current one in a cycle: those
    #: sharing the most features with it (0: every view around it)
    candidates: int = 32

    def check(self) -> None:
        self.recovery.check()
        if self.candidates < 0:
            raise ConfigError(
                f"navigation.candidates: {self.candidates}; allowed: 0 (no limit) or more"
            )
        if not (math.isfinite(self.min_success) and 0.0 <= self.min_success <= 1.0):
            raise ConfigError(
                f"navigation.min_success: {self.min_success:g}; allowed: between 0 and 1"
            )


@dataclass
class TrainingConfig:
    """Training runs for the time-to-convergence estimators (section III-B)."""

    runs: int = 150
    seed: int = 0
    #: nearest reference views tried as the target of a run (0: every view)
    candidates: int = 0
    #: views: near a random reference view (displaced by up to spread_translation x working
    #: distance and spread_rotation_deg), like the transitions between neighbouring views the
    #: paper trains on; scene: anywhere in the task space (Simulator.random_pose)
    starts: str = "views"
    spread_translation: float = 0.4
    spread_rotation_deg: float = 8.0
    max_iterations: int = 80
    #: a transition has converged when every feature error is within this ratio of its start
    convergence_ratio: float = 0.1
    validation_fraction: float = 0.15
    test_fraction: float = 0.25


@dataclass
class CeilingConfig:
    """The label-noise ceiling of r (framework/noise_ceiling.py): disturbed replays of the
    converged training runs."""

    #: replays per converged run (0: no ceiling)
    probes: int = 0
    #: the disturbance: x working distance, and degrees
    translation: float = 0.005
    rotation_deg: float = 0.2
    #: replay only the first this many converged runs (0: every one)
    runs: int = 0


@dataclass
class StudyConfig:
    """The estimation study (job=cost_study): models as NAME:INPUTS."""

    models: list[str] = field(
        default_factory=lambda: ["mlp:f", "mlp:f+c", "linear:f", "linear:f+c"]
    )
    #: cross-validation by run over this many folds (r_cv in table2); 0: none
    folds: int = 5
    ceiling: CeilingConfig = field(default_factory=CeilingConfig)


@dataclass
class EdgeStudyConfig:
    """The edge study (job=edge_study): transitions along sampled view-graph edges, each from
    the source view's pose to the target view, under the stop rule."""

    #: directed edges sampled (all of them when the graph has fewer)
    edges: int = 60
    seed: int = 0
    #: iterations a transition may take
    budget: int = 80
    #: only edges whose views share at least this many features (neighbouring views)
    min_shared: int = 15

    def check(self) -> None:
        for name, least in (("edges", 1), ("seed", 0), ("budget", 1), ("min_shared", 3)):
            if getattr(self, name) < least:
                raise ConfigError(
                    f"edge_study.{name}: {getattr(self, name)}; allowed: {least} or more"
                )


@dataclass
class ShardConfig:
    """One share of a job's slow part (its training runs, or the view-graph edges of an
    estimator that simulates them) for a job of a multirun (framework/shards.py): with
    ``count`` K > 0, the job does only block ``index`` of K into the cache and exits."""

    index: int = 0
    #: shards the work is split into; 0: none (the job runs as configured)
    count: int = 0

    def check(self) -> None:
        if self.count < 0:
            raise ConfigError(f"shard.count: {self.count}; allowed: 0 (no shards) or more")
        if self.count == 0 and self.index != 0:
            raise ConfigError(f"shard.index: {self.index}; allowed: 0 (shard.count is 0)")
        if self.count and not 0 <= self.index < self.count:
            raise ConfigError(
                f"shard.index: {self.index}; allowed: 0 to {self.count - 1} "
                f"(shard.count {self.count})"
            )


@dataclass
class RecordingConfig:
    """The Rerun recording ``run.rrd`` of every run."""

    enabled: bool = True
    #: JPEG quality of the logged camera images.
    jpeg_quality: int = 80
    #: Log every n-th camera image and the last (scalars are logged every step).
    image_every: int = 2
    #: Encode and log on a thread of the recorder's own (the loop hands each cycle over and
    #: goes on): for machines with a core to spare; on two cores the loop keeps both busy
    #: and the thread's contention costs more than it saves (benchmarks/recording_overhead.py)
    background: bool = False


@dataclass
class Config:
    simulator: dict[str, Any] = field(default_factory=lambda: {"name": "globe"})
    extractor: dict[str, Any] = field(default_factory=lambda: {"name": "sift"})
    strategy: dict[str, Any] = field(default_factory=lambda: {"name": "fixed"})
    estimator: dict[str, Any] = field(default_factory=lambda: {"name": "mlp"})
    controller: dict[str, Any] = field(default_factory=lambda: {"name": "epipolar"})
    #: what the live camera does to its images (framework/perturbation.py)
    perturbation: dict[str, Any] = field(default_factory=lambda: {"name": "none"})
    stop: StopRule = field(default_factory=StopRule)
    teach: TeachConfig = field(default_factory=TeachConfig)
    moments: MomentsConfig = field(default_factory=MomentsConfig)
    matcher: MatcherSettings = field(default_factory=MatcherSettings)
    task: TaskConfig = field(default_factory=TaskConfig)
    recording: RecordingConfig = field(default_factory=RecordingConfig)
    criteria: CriteriaSettings = field(default_factory=CriteriaSettings)
    graph: GraphConfig = field(default_factory=GraphConfig)
    navigation: NavigationConfig = field(default_factory=NavigationConfig)
    training: TrainingConfig = field(default_factory=TrainingConfig)
    study: StudyConfig = field(default_factory=StudyConfig)
    edge_study: EdgeStudyConfig = field(default_factory=EdgeStudyConfig)
    shard: ShardConfig = field(default_factory=ShardConfig)
    #: what a run does: servo (a task), scene (teach-in, training and the view graph with its
    #: diagnostics), cost_study (train and compare the estimators) or edge_study (servo along
    #: sampled view-graph edges)
    job: str = "servo"
    seed: int = 0
    #: Teach-in views, textures, datasets and models, keyed by their settings.
    cache_dir: str = "runs/cache"
    #: Worker processes for teach-in and training runs (0: one per core).
    workers: int = 0
    #: a run (sweep) directory given on the command line that holds an earlier run (sweep)
    #: is refused; true: the earlier one is replaced (framework/overrides.py)
    overwrite: bool = False
    #: Extra plugin modules to import and register (no packaging needed).
    plugins: list[str] = field(default_factory=list)
    #: A free-form label carried into result.json (e.g. the experiment's name).
    experiment: str = ""


def validate(cfg: DictConfig | dict) -> Config:
    """The typed config, or :class:`ConfigError` naming the offending key."""
    try:
        raw = OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig) else cfg
    except InterpolationResolutionError as exc:  # ${nope}, ${oc.env:UNSET}
        raise ConfigError(
            f"{exc.full_key or '?'}: {str(exc).splitlines()[0]}; allowed: a value, or an "
            "interpolation of a setting the config has (${oc.env:NAME}: a variable that is set)"
        ) from None
    raw = {k: v for k, v in raw.items() if k != "hydra"}
    if "plugins" in raw and not isinstance(raw["plugins"], list | tuple):
        name = raw["plugins"]
        raise ConfigError(
            f"plugins: '{name}' is not a list; allowed: a list of modules, e.g. plugins=[{name}]"
        )
    check_bools(Config, raw)
    try:
        merged = OmegaConf.merge(OmegaConf.structured(Config), raw)
        cfg = OmegaConf.to_object(merged)
    except OmegaConfBaseException as exc:
        key = getattr(exc, "full_key", None)
        found = None if key else _not_settings(Config, raw)
        if found:  # stop=fast: a group of settings given one value (OmegaConf names no key)
            key, value, names = found
            raise ConfigError(
                f"{key}: '{value}' is one value, and {key} is settings, no config group; "
                f"allowed: {key}.NAME=VALUE, NAME one of {', '.join(names)}"
            ) from None
        expected = _expected(Config, key) if key else None
        if expected:  # stop.max_iterations=abc: what the value is, and what is allowed
            raise ConfigError(f"{key}: '{_at(raw, key)}'; allowed: {expected}") from None
        raise ConfigError(f"{key or '?'}: {str(exc).splitlines()[0]}") from None
    cfg.stop.check()
    cfg.navigation.check()
    cfg.teach.check()
    cfg.edge_study.check()
    check_ranges(cfg)
    cfg.shard.check()
    return cfg


#: what a setting of each type allows, in the words of an error line
KINDS_ALLOWED = {int: "an integer", float: "a number", bool: "true or false", str: "a string"}


def _expected(schema: Any, key: str) -> str | None:
    """What the setting ``key`` (dotted) of the dataclass ``schema`` allows: "an integer",
    "a list of ..."; None for a key the schema does not type."""
    *groups, name = key.split(".")
    for group in groups:
        fields = (
            {f.name: f for f in dataclasses.fields(schema)}
            if dataclasses.is_dataclass(schema)
            else {}
        )
        if group not in fields:
            return None
        schema = typing.get_type_hints(schema).get(group)
    if not dataclasses.is_dataclass(schema):
        return None
    hint = typing.get_type_hints(schema).get(name)
    if hint in KINDS_ALLOWED:
        return KINDS_ALLOWED[hint]
    if typing.get_origin(hint) in (list, tuple):
        args = [a for a in typing.get_args(hint) if a is not Ellipsis]
        inner = KINDS_ALLOWED.get(args[0]) if args else None
        return "a list" + (f" of {inner.split(' ', 1)[1]}s" if inner else "")
    return None


def _at(raw: Any, key: str) -> Any:
    """The value at the dotted ``key`` of the nested mapping ``raw`` (None: not there)."""
    for part in key.split("."):
        if not isinstance(raw, dict) or part not in raw:
            return None
        raw = raw[part]
    return raw


def _not_settings(schema: Any, raw: Any, prefix: str = "") -> tuple[str, Any, list[str]] | None:
    """The first key of ``raw`` whose schema is a group of settings (a dataclass) and whose
    value is not a mapping: (key, value, the group's setting names)."""
    if not isinstance(raw, dict):
        return None
    for f in dataclasses.fields(schema):
        default = f.default if f.default_factory is dataclasses.MISSING else f.default_factory()
        if f.name not in raw or not dataclasses.is_dataclass(default):
            continue
        key, value = prefix + f.name, raw[f.name]
        if not isinstance(value, dict):
            return key, value, sorted(g.name for g in dataclasses.fields(default))
        found = _not_settings(default, value, f"{key}.")
        if found:
            return found
    return None


#: (key, low, high) of every number the core's schema holds; None: no bound; a tuple bound is
#: open (excluded). Plugin groups check their own (``check()`` of their settings).
RANGES = (
    ("seed", 0, None),
    ("workers", 0, None),
    ("moments.max_points", 3, None),
    ("matcher.ratio", (0.0,), 1.0),
    ("matcher.ransac_px", (0.0,), None),
    ("matcher.ransac_min", 8, None),
    ("matcher.consistency_deg", 0.0, 180.0),
    ("matcher.consistency_scale", 0.0, None),
    ("task.perturb_translation", 0.0, None),
    ("task.perturb_rotation_deg", 0.0, 180.0),
    ("task.pairs", 0, None),
    ("task.pair", 0, None),
    ("task.pair_seed", 0, None),
    ("recording.jpeg_quality", 1, 100),
    ("recording.image_every", 1, None),
    ("criteria.n_min", 3, None),
    ("criteria.n_max", 4, None),
    ("criteria.bins", 1, None),
    ("graph.min_shared", 3, None),
    ("graph.neighbours", 1, None),
    ("graph.shortlist", 0, None),
    ("graph.strongest", 0, None),
    ("graph.reprojection_px", 0.0, None),
    ("graph.alias_px", 0.0, None),
    ("training.runs", 1, None),
    ("training.seed", 0, None),
    ("training.candidates", 0, None),
    ("training.spread_translation", 0.0, None),
    ("training.spread_rotation_deg", 0.0, 180.0),
    ("training.max_iterations", 1, None),
    ("training.convergence_ratio", (0.0,), (1.0,)),
    ("training.validation_fraction", (0.0,), (1.0,)),  # early stopping needs held-out runs
    ("training.test_fraction", 0.0, (1.0,)),
)  # study.ceiling.*: checked with their own messages (framework/training.py)


def check_ranges(cfg: Config) -> None:
    """Every number of :data:`RANGES` within its range, or one :class:`ConfigError` line."""
    for key, low, high in RANGES:
        value: Any = cfg
        for part in key.split("."):
            value = getattr(value, part)
        check_range(
            key,
            value,
            low[0] if isinstance(low, tuple) else low,
            high[0] if isinstance(high, tuple) else high,
            low_open=isinstance(low, tuple),
            high_open=isinstance(high, tuple),
        )
    if cfg.criteria.n_max <= cfg.criteria.n_min:
        raise ConfigError(
            f"criteria.n_max: {cfg.criteria.n_max}; allowed: more than criteria.n_min "
            f"({cfg.criteria.n_min})"
        )
    if cfg.graph.index not in METHODS:
        raise ConfigError(f"graph.index: '{cfg.graph.index}'; allowed: {', '.join(METHODS)}")
    if cfg.training.starts not in ("views", "scene"):
        raise ConfigError(f"training.starts: '{cfg.training.starts}'; allowed: views, scene")
    if 0 < cfg.matcher.consistency_scale < 1:
        raise ConfigError(
            f"matcher.consistency_scale: {cfg.matcher.consistency_scale:g}; allowed: 0 (off) "
            "or a factor >= 1"
        )
    if cfg.task.pairs and cfg.task.pair >= cfg.task.pairs:
        raise ConfigError(
            f"task.pair: {cfg.task.pair}; allowed: 0 to {cfg.task.pairs - 1} (task.pairs)"
        )
    if not cfg.task.pairs and cfg.task.start and cfg.task.start == cfg.task.goal:
        raise ConfigError(
            f"task.start and task.goal: both '{cfg.task.start}'; allowed: a start other than "
            'the goal, or task.start="" (the goal displaced by task.perturb_translation and '
            "task.perturb_rotation_deg)"
        )
    unperturbed = "task.pairs" if cfg.task.pairs else "task.start" if cfg.task.start else ""
    for key in ("perturb_translation", "perturb_rotation_deg"):
        value = getattr(cfg.task, key)
        # the start is a view or a named pose, as given
        if unperturbed and value != getattr(TaskConfig, key):
            raise ConfigError(
                f"task.{key}: {value:g} has no effect with {unperturbed} set (the start is "
                'then a view as it is); allowed: with task.start="" and task.pairs=0 (the '
                "goal displaced)"
            )
    if not cfg.task.pairs and cfg.task.pair:  # no random pairs: the pair would be ignored
        raise ConfigError(
            f"task.pair: {cfg.task.pair}; allowed: 0 (task.pairs is 0: the task is task.start "
            "and task.goal), or task.pairs > task.pair"
        )
    held_out = cfg.training.validation_fraction + cfg.training.test_fraction
    if held_out >= 1.0:  # no training runs left
        raise ConfigError(
            f"training.test_fraction: {cfg.training.test_fraction:g}; allowed: less than 1 - "
            f"training.validation_fraction ({1.0 - cfg.training.validation_fraction:g}), so "
            "that runs are left to train on"
        )
