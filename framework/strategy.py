"""The switching-strategy interface: which reference view the controller servos to
(paper, section III-C and IV).

A strategy only chooses views; it never moves the camera. It gets a :class:`Navigation` at the
start (the views, the view graph with its Dijkstra costs, the estimator, and the means to match
the current image against any view) and an :class:`Observation` after every control cycle.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from framework.criteria import CriteriaSettings, control_criteria
from framework.estimator import Estimator, Start, checked
from framework.moments import feature_error
from framework.transition import TransitionSettings
from framework.types import Features, Intrinsics, MatchedSet, ReferenceView

if TYPE_CHECKING:
    from framework.graph import ViewGraph


@dataclass
class Observation:
    """What a strategy sees after one control cycle.

    ``settled`` is the controller's arrival test at the current view (the stop rule's
    tolerance held for its settle steps); ``features`` are the current image's keypoints.
    ``reached``: the transition to the current view has converged by the rule the estimator's
    and the view graph's costs count to (section III-B: every feature error within 10% of
    the training runs' mean initial error, :attr:`Navigation.transition`), long before the
    camera settles: what converging further gains, no cost tells. False without that rule.
    """

    iteration: int
    current_view: str
    matched: MatchedSet
    error: np.ndarray
    settled: bool
    features: Features
    reached: bool = False


@dataclass
class Candidate:
    """A reference view seen from the current image: its matches and estimated cost."""

    view: str
    matches: int
    cost: float = float("nan")


@dataclass
class Navigation:
    """Everything a strategy may consult. ``graph`` is ``None`` for a single-view task;
    ``estimator`` is ``None`` when no strategy asked for one."""

    views: Mapping[str, ReferenceView]
    goal: str
    start_features: Features
    match: Callable[[Features, str], MatchedSet]
    intrinsics: Intrinsics
    criteria: CriteriaSettings
    graph: ViewGraph | None = None
    estimator: Estimator | None = None
    #: the simulator's current state (for estimators that simulate, such as the oracle)
    state: Callable[[], Any] = field(default=lambda: None)
    max_points: int = 200
    #: transitions (from view, to view) that failed in this run (:mod:`framework.recovery`):
    #: never a candidate again from that view
    failed: set[tuple[str, str]] = field(default_factory=set)
    #: a candidate needs at least this estimated probability of converging (with an
    #: estimator; ``navigation.min_success``)
    min_success: float = 0.0
    #: :meth:`around` keeps at most this many views (``navigation.candidates``; 0: all)
    most: int = 0
    #: the convergence rule the estimator's costs count to (:attr:`Observation.reached`;
    #: None without an estimator)
    transition: TransitionSettings | None = None

    def locate(self, features: Features) -> str:
        """The reference view sharing the most features with ``features``: where the camera
        is, in the view graph's terms."""
        return max(self.views, key=lambda vid: len(self.match(features, vid)))

    def around(self, view: str, radius: int) -> list[str]:
        """Views within ``radius`` graph edges of ``view`` (all views without a graph), at
        most ``most`` of them: ``view`` and those sharing the most features with it (the view
        graph's counts), so that the views a strategy matches in a cycle do not grow with
        the number of views (on a 10-degree globe grid a view has about 180 neighbours)."""
        if self.graph is None:
            return list(self.views)
        near = self.graph.neighbourhood(view, radius)
        if self.most <= 0 or len(near) <= self.most:
            return near
        shared = self.graph.shared[self.graph.ids.index(view)]
        index = {v: k for k, v in enumerate(self.graph.ids)}
        ranked = sorted(near, key=lambda v: (v != view, -int(shared[index[v]]), index[v]))
        keep = set(ranked[: self.most])
        return [v for v in near if v in keep]

    def fail(self, a: str, b: str) -> None:
        """The transition from ``a`` to ``b`` failed, or cannot start: never a candidate from
        ``a`` again in this run, and the view graph re-plans without that edge."""
        self.failed.add((a, b))
        if self.graph is not None and a:
            self.graph.forbid(a, b)

    def least_matches(self, min_matches: int = 0) -> int:
        """The matches a candidate needs: ``min_matches``, and never fewer than n_min (nor 3,
        the fewest the moments are defined for)."""
        return max(self.criteria.n_min, 3, min_matches)

    def no_start_view(self, min_matches: int = 0) -> RuntimeError:
        """The error of a strategy that finds no candidate for the start image."""
        return RuntimeError(
            f"no reference view on a path to the goal shares {self.least_matches(min_matches)} "
            "features with the start image"
        )

    def candidates(
        self,
        features: Features,
        views: Iterable[str],
        min_matches: int = 0,
        current: str | None = None,
    ) -> list[Candidate]:
        """The views among ``views`` sharing at least ``min_matches`` (and never fewer than
        ``n_min``) features with ``features``, with the estimated cost of servoing there (when
        there is an estimator, whose estimated probability of converging must then be at
        least ``min_success``). A view whose transition from ``current`` failed in this run
        is none."""
        found, sets = [], []
        least = self.least_matches(min_matches)
        for vid in views:
            if (current, vid) in self.failed:
                continue
            m = self.match(features, vid)
            if len(m) >= least and np.all(np.isfinite(self.views[vid].interaction)):
                found.append(Candidate(vid, len(m)))
                sets.append(m)
        if found and self.estimator is not None:
            f = np.array([feature_error(m, self.max_points) for m in sets])
            c = np.array([control_criteria(m, self.intrinsics, self.criteria) for m in sets])
            state = self.state()
            estimate = checked(
                self.estimator.estimate(f, c, [Start(state, x.view) for x in found]),
                len(found),
                self.estimator,
            )
            success = np.asarray(estimate.success, dtype=float)
            for cand, cost in zip(found, estimate.expected, strict=True):
                cand.cost = float(cost)
            found = [x for x, p in zip(found, success, strict=True) if p >= self.min_success]
        return found


class Strategy(ABC):
    """Base class of every strategy plugin."""

    #: whether the run must build the view graph and the estimator for this strategy
    needs_graph: bool = True
    #: scalars about the last decision, for recorders (e.g. ``{"estimated_cost": 42.0}``)
    diagnostics: dict[str, float]

    def views_needed(self, goal: str, grid: list[str]) -> list[str]:
        """The reference views this strategy may servo to; they are taught before the run.
        By default every view of the scene's grid."""
        return list(grid)

    @abstractmethod
    def start(self, nav: Navigation) -> str:
        """The first reference view to servo to."""

    @abstractmethod
    def select(self, observation: Observation) -> str:
        """The reference view for the next control cycle (the current one to stay)."""

    def recovered(self, view: str) -> None:
        """The run went back to ``view`` after a failed transition (:mod:`framework.recovery`);
        the view graph has lost that edge and re-planned. A strategy that keeps a plan makes a
        new one from ``view`` here; by default nothing."""
        return None
