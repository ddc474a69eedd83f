"""The view graph (paper, section III-C.1): reference views as nodes, overlaps as edges.

An edge joins two views sharing at least ``min_shared`` (five) features. Which pairs are
matched is ``graph.index``: ``all_pairs`` votes on every pair (O(n^2) matchings); ``flann``
only on each view's ``graph.shortlist`` partners of most votes of one descriptor index over
all views (:mod:`framework.view_index`), as image retrieval shortlists the images it then
verifies (with ``graph.shortlist=0``: every pair with ``min_shared`` votes, which on the globe
leaves out almost nothing: chance votes); ``auto`` (the default) is ``all_pairs`` up to
:data:`INDEX_PAIRS` pairs and ``flann`` beyond, so the experiments' grids keep the graph of
every pair and dense grids do not compare every pair. Each view is matched against all its
candidate views at once, both directions of a pair from one distance matrix
(:meth:`framework.matching.Matcher.match_many`: the results of
:meth:`~framework.matching.Matcher.match_both`, pair by pair), the rows of views spread over
the run's worker processes when there are many pairs. On dense grids of views only each
view's ``graph.strongest`` partners of most votes go on to RANSAC (:func:`overlaps`), so the
verification grows with the views, not the pairs. Each direction of an edge carries the
estimated time to converge from one view to the other, from the matched set between them
(eq. 1-9 through the configured estimator); a direction the estimator says does not converge
(infinite expected cost, see :mod:`framework.estimator`) has no edge. Dijkstra (networkx)
gives every view's cost-to-go to the goal, the number of nodes on that path and the next view
on it. The pairwise matches are cached (keyed by the method too); costs are recomputed for
the estimator at hand.
"""

from __future__ import annotations

import json
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import networkx as nx
import numpy as np

from framework.cache import Cache, digest
from framework.criteria import CriteriaSettings, control_criteria
from framework.estimator import Estimate, Estimator, Start, checked
from framework.geometry import transfer
from framework.matching import FeatureBank, Matcher
from framework.moments import feature_error
from framework.types import Intrinsics, MatchedSet, ReferenceView
from framework.view_index import Index, Search, shortlist, votes

FORMAT = 2
#: how the pairs to match are chosen (``graph.index``)
METHODS = ("auto", "all_pairs", "flann")
#: ``auto``: every pair while there are at most this many (seconds of votes), the index's
#: shortlists beyond
INDEX_PAIRS = 20000
#: the index's queries in this many slices over the workers (each builds the index once)
SEARCH_PARTS = 16


def resolve(method: str, views: int) -> str:
    """The way of choosing pairs ``method`` means for ``views`` views (``auto``: ``all_pairs``
    up to :data:`INDEX_PAIRS` pairs, ``flann`` beyond)."""
    if method not in METHODS:
        raise ValueError(f"graph.index: '{method}'; allowed: {', '.join(METHODS)}")
    if method == "auto":
        return "all_pairs" if views * (views - 1) // 2 <= INDEX_PAIRS else "flann"
    return method


@dataclass
class Overlaps:
    """Shared features of the matched pairs, and f(I), c(I) of every directed edge.

    ``shared[i, j]`` (symmetric) is the number of matches of view min(i, j)'s image (current)
    against view max(i, j) (reference) for every pair that was matched; a pair the index left
    out (``graph.index=flann``, fewer votes than ``min_shared``) has 0, which only the
    diagnostics of a broken chain of views read (:func:`framework.scene.unreachable`).
    ``reprojection[k]``: the median over edge k's matches of how far the taught geometry puts
    each reference keypoint from the keypoint it matched, in pixels
    (:class:`TaughtGeometry`; NaN where the views have no depths): about a pixel for a true
    edge, hundreds for one of repeated texture."""

    ids: list[str]
    shared: np.ndarray  # (n, n)
    edges: np.ndarray  # (m, 2) indices (i, j), i -> j, shared >= min_shared
    f: np.ndarray  # (m, 6)
    c: np.ndarray  # (m, 7)
    reprojection: np.ndarray | None = None  # (m,) pixels

    def __post_init__(self) -> None:
        if self.reprojection is None:
            self.reprojection = np.full(len(self.edges), np.nan)

    def repeated_texture(self, alias_px: float) -> np.ndarray:
        """(m,) which edges' matches the taught geometry puts a median of more than
        ``alias_px`` pixels off: repeated texture, no shared part of the scene
        (``graph.alias_px``; 0: none). An edge without depths to check by (NaN) is none."""
        if alias_px <= 0:
            return np.zeros(len(self.edges), dtype=bool)
        return np.asarray(self.reprojection, dtype=float) > alias_px

    def save(self, path: Path) -> None:
        with open(path, "wb") as fh:
            np.savez_compressed(
                fh,
                format=FORMAT,
                ids=json.dumps(self.ids),
                shared=self.shared,
                edges=self.edges,
                f=self.f,
                c=self.c,
                reprojection=self.reprojection,
            )

    @classmethod
    def load(cls, path: Path) -> Overlaps:
        with np.load(path) as z:
            if int(z["format"]) != FORMAT:
                raise ValueError(f"{path}: overlap format {int(z['format'])}, expected {FORMAT}")
            return cls(
                json.loads(str(z["ids"])),
                z["shared"],
                z["edges"],
                z["f"],
                z["c"],
                z["reprojection"],
            )


@dataclass(frozen=True)
class TaughtGeometry:
    """The views' known poses and their keypoints' taught depths (:mod:`framework.depth`),
    against which a match between two views is checked (``graph.reprojection_px``): the
    reference keypoint carried by its depth and the two poses to the other view must land
    within ``tolerance`` (normalised units) of the keypoint it matched. A robot knows where
    it took its views; a match of repeated texture, consistent with the epipolar geometry
    but not with the depths, fails it. Views without depths (NaN) are not checked."""

    poses: np.ndarray  # (n, 4, 4) camera to world
    depths: np.ndarray  # (n, width), NaN where unknown or padding
    #: normalised units; 0: nothing is left out (:meth:`consistent` keeps every match)
    tolerance: float
    #: pixels per normalised unit (the focal length), for :meth:`median_px`
    focal: float = 1.0

    @classmethod
    def of(
        cls, views: Sequence[ReferenceView], tolerance: float, focal: float = 1.0
    ) -> TaughtGeometry:
        width = max([len(v.features) for v in views] + [1])
        depths = np.full((len(views), width), np.nan)
        for k, v in enumerate(views):
            if v.depths is not None:
                depths[k, : len(v.depths)] = v.depths
        return cls(np.stack([v.pose for v in views]), depths, float(tolerance), float(focal))

    def offsets(self, m: MatchedSet, current: int, reference: int) -> np.ndarray:
        """How far (normalised) each reference keypoint of ``m`` lands from the keypoint of
        view ``current`` it matched; NaN without a depth, inf behind the camera."""
        Z = self.depths[reference, m.ref_index]
        seen = transfer(m.ref_positions, Z, self.poses[reference], self.poses[current])
        off = np.linalg.norm(seen - m.positions, axis=1)
        return np.where(np.isnan(Z), np.nan, np.where(np.isnan(off), np.inf, off))

    def median_px(self, m: MatchedSet, current: int, reference: int) -> float:
        """The median of :meth:`offsets` in pixels (NaN where no match has a depth)."""
        off = self.offsets(m, current, reference)
        off = off[~np.isnan(off)]
        return float(np.median(off) * self.focal) if len(off) else float("nan")

    def consistent(self, m: MatchedSet, current: int, reference: int) -> MatchedSet:
        """The matches of ``m`` (view ``current``'s keypoints against view ``reference``'s)
        that the taught geometry confirms, or cannot check (every match with no tolerance)."""
        if self.tolerance <= 0:
            return m
        off = self.offsets(m, current, reference)
        keep = np.isnan(off) | (off <= self.tolerance)  # behind the camera (inf): not kept
        return m if keep.all() else m.subset(np.flatnonzero(keep))


def candidate_pairs(
    views: Mapping[str, ReferenceView],
    norm: int,
    method: str,
    min_shared: int,
    neighbours: int,
    length: int = 0,
    search: Search | None = None,
) -> list[tuple[int, int]]:
    """The pairs (i, j), i < j, of view indices to match: every pair (``all_pairs``) or those
    with at least ``min_shared`` votes of the descriptor index (``flann``, ``neighbours``
    nearest descriptors per descriptor) that are among the ``length`` of most votes of either
    view (``graph.shortlist``; 0: every such pair). ``search``: the index's queries in worker
    processes (:func:`framework.view_index.votes`)."""
    n = len(views)
    method = resolve(method, n)
    if method == "all_pairs":
        return [(i, j) for i in range(n) for j in range(i + 1, n)]
    count = votes([v.features for v in views.values()], norm, neighbours, search)
    chosen = shortlist(count, length, min_shared) if length > 0 else count >= min_shared
    i, j = np.nonzero(np.triu(chosen, k=1))
    return list(zip(i.tolist(), j.tolist(), strict=True))


#: run ``fn(rig, item)`` for every item (in worker processes): :func:`framework.workers.
#: parallel_map` with the run's config
Spread = Callable[[Callable[[Any, Any], Any], Sequence[Any]], list[Any]]
#: below this many pairs the matching stays in this process (a few seconds), on float32
#: products (torch's import and kernel builds would cost more than bfloat16 saves)
SPREAD_PAIRS = 20000


def overlaps(
    views: Mapping[str, ReferenceView],
    matcher: Matcher,
    intrinsics: Intrinsics,
    criteria: CriteriaSettings,
    min_shared: int,
    max_points: int,
    method: str,
    neighbours: int,
    spread: Spread | None = None,
    strongest: int = 0,
    length: int = 0,
    reprojection_px: float = 0.0,
) -> Overlaps:
    """Match the candidate pairs of views (:func:`candidate_pairs`, the index's shortlists
    ``length`` long; with ``reprojection_px`` > 0 only the matches the taught geometry
    confirms count, :class:`TaughtGeometry`): each pair once for the
    count, both directions for the edges' f(I) and c(I); each view against all its candidates
    at once (:meth:`framework.matching.Matcher.match_many`), over worker processes
    (``spread``) when there are many pairs.

    ``strongest`` > 0: first the cheap stages of every candidate pair
    (:meth:`~framework.matching.Matcher.vote_many`: descriptors and the orientation and scale
    vote, no RANSAC), then RANSAC, f and c only for each view's ``strongest`` partners by
    votes (a pair stays when it is among the strongest of either view), as retrieval-based
    structure from motion verifies only an image's best-ranked matches. A view with at most
    that many partners keeps them all, so the graph is the one of every pair until the grid
    is dense enough (on the globe: finer than 30 degrees); the pairs left out share 0 in
    ``shared`` and have no edge. That makes the verification grow with the number of views,
    not with the pairs, whose vote is about half of the matching's cost. With the index
    (``flann``) only the shortlisted pairs are voted on: on dense grids neither the vote nor
    the verification compares every pair."""
    ids = list(views)
    n = len(ids)
    bank = FeatureBank.of([views[v].features for v in ids])
    shared = np.zeros((n, n), dtype=int)
    with tempfile.TemporaryDirectory(prefix="view-bank-") as folder:

        def saved() -> str:
            if not any(Path(folder).iterdir()):
                bank.save(Path(folder))
            return folder

        def search(k: int, descriptors: int) -> np.ndarray:
            """The index's queries, split over the workers (each builds the same index)."""
            cuts = np.linspace(0, descriptors, SEARCH_PARTS + 1).astype(int)
            parts = [(int(a), int(b)) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]
            jobs = [(_nearest_rows, saved(), part, k) for part in parts]
            return np.concatenate(spread(_rows_job, jobs))

        wide = spread is not None and n * (n - 1) // 2 >= SPREAD_PAIRS
        targets: dict[int, list[int]] = {}
        for i, j in candidate_pairs(
            views, matcher.norm, method, min_shared, neighbours, length, search if wide else None
        ):
            targets.setdefault(i, []).append(j)
        rows = sorted(targets.items())
        many = sum(len(t) for _, t in rows) >= SPREAD_PAIRS

        def run(fn: Callable, rows: list, *settings: Any) -> list:
            if spread is None or not many:
                return fn(matcher, intrinsics, bank, rows, *settings)
            jobs = [(fn, saved(), part, *settings) for part in _balanced(rows, 64)]
            return [row for part in spread(_rows_job, jobs) for row in part]

        if strongest > 0 and any(len(t) > strongest for _, t in rows):
            voted = run(_vote_rows, rows, many)
            floor = min(min_shared, matcher.settings.ransac_min)
            for i, js, sizes in voted:  # below the floor the vote is match_many's count
                shared[i, js] = shared[js, i] = np.where(sizes < floor, sizes, 0)
            rows = _strongest(voted, n, strongest, floor)
        geometry = TaughtGeometry.of(
            [views[v] for v in ids], reprojection_px / intrinsics.fx, intrinsics.fx
        )
        found = run(_match_rows, rows, criteria, min_shared, max_points, many, geometry)
    directed: list[tuple[int, int, np.ndarray, np.ndarray, float]] = []
    for i, js, counts, edges in found:
        shared[i, js] = shared[js, i] = counts
        directed += edges
    directed = sorted(
        (e for e in directed if np.all(np.isfinite(views[ids[e[1]]].interaction))),
        key=lambda e: (e[0], e[1]),
    )
    return Overlaps(
        ids,
        shared,
        np.array([(i, j) for i, j, *_ in directed], dtype=int).reshape(-1, 2),
        np.array([e[2] for e in directed]).reshape(-1, 6),
        np.array([e[3] for e in directed]).reshape(-1, 7),
        np.array([e[4] for e in directed], dtype=float),
    )


def _strongest(
    voted: Sequence[tuple[int, list[int], np.ndarray]], n: int, k: int, floor: int
) -> list[tuple[int, list[int]]]:
    """The rows (i, partners j > i) to verify: pairs with at least ``floor`` votes that are
    among the ``k`` of most votes of i or of j (ties to the lower index)."""
    votes = np.zeros((n, n), dtype=int)
    for i, js, sizes in voted:
        votes[i, js] = votes[js, i] = sizes
    chosen = shortlist(votes, k, floor)
    rows = []
    for i in range(n):
        js = np.flatnonzero(chosen[i, i + 1 :]) + i + 1
        if len(js):
            rows.append((i, js.tolist()))
    return rows


def _balanced(rows: list, parts: int) -> list[list]:
    """``rows`` (i, targets) in up to ``parts`` lists of about as many targets each."""
    parts = max(1, min(parts, len(rows)))
    load, out = [0] * parts, [[] for _ in range(parts)]
    for row in sorted(rows, key=lambda r: -len(r[1])):
        k = int(np.argmin(load))
        out[k].append(row)
        load[k] += len(row[1])
    return [p for p in out if p]


def _match_rows(
    matcher: Matcher,
    intrinsics: Intrinsics,
    bank: FeatureBank,
    rows: Sequence[tuple[int, list[int]]],
    criteria: CriteriaSettings,
    min_shared: int,
    max_points: int,
    bfloat16: bool,
    geometry: TaughtGeometry | None = None,
) -> list[tuple[int, list[int], list[int], list]]:
    """For each row (view i, its candidate views): the shared counts, and the directed edges
    i -> j and j -> i (with at least three matches) with their f(I), c(I) and median
    reprojection (:meth:`TaughtGeometry.median_px`); with a ``geometry`` of some tolerance,
    of the matches it confirms (a pair left with fewer than ``min_shared`` has no edge)."""
    out = []
    for i, js in rows:
        counts, edges = [], []
        for j, (count, forward, back) in zip(
            js,
            matcher.match_many(bank.features(i), bank, js, min_shared, bfloat16=bfloat16),
            strict=True,
        ):
            if geometry is not None and geometry.tolerance > 0 and forward is not None:
                forward, back = geometry.consistent(forward, i, j), geometry.consistent(back, j, i)
                count = len(forward)
                if count < min_shared or len(back) < min_shared:
                    forward = back = None
            counts.append(count)
            for a, b, m in ((i, j, forward), (j, i, back)):
                if m is not None and len(m) >= 3:
                    edges.append(
                        (
                            a,
                            b,
                            feature_error(m, max_points),
                            control_criteria(m, intrinsics, criteria),
                            geometry.median_px(m, a, b) if geometry is not None else np.nan,
                        )
                    )
        out.append((i, list(js), counts, edges))
    return out


def _vote_rows(
    matcher: Matcher,
    intrinsics: Intrinsics,
    bank: FeatureBank,
    rows: Sequence[tuple[int, list[int]]],
    bfloat16: bool,
) -> list[tuple[int, list[int], np.ndarray]]:
    """For each row (view i, its candidate views): the votes of each pair
    (:meth:`framework.matching.Matcher.vote_many`)."""
    return [
        (i, list(js), matcher.vote_many(bank.features(i), bank, js, bfloat16=bfloat16))
        for i, js in rows
    ]


_BANK: dict[str, FeatureBank] = {}
_INDEX: list[tuple[FeatureBank, Index]] = []


def _nearest_rows(
    matcher: Matcher, intrinsics: Intrinsics, bank: FeatureBank, rows: tuple[int, int], k: int
) -> np.ndarray:
    """The ``k`` nearest descriptors (:meth:`framework.view_index.Index.nearest`) of the
    bank's descriptors ``rows[0]:rows[1]`` (the views' descriptors one after another), in
    the index over all of them, which a worker builds once per bank."""
    if not _INDEX or _INDEX[0][0] is not bank:
        every = np.concatenate([bank.descriptors[v, :m] for v, m in enumerate(bank.counts)])
        _INDEX[:] = [(bank, Index(every, matcher.norm))]
    return _INDEX[0][1].nearest(k, rows)


def _rows_job(rig: Any, job: tuple) -> Any:
    """In a worker: ``fn`` (:func:`_match_rows`, :func:`_vote_rows`, :func:`_nearest_rows`)
    on the bank the parent saved (mapped, not copied)."""
    fn, folder, rows, *settings = job
    if folder not in _BANK:
        _BANK.clear()
        _BANK[folder] = FeatureBank.load(Path(folder))
    return fn(rig.matcher, rig.sim.intrinsics, _BANK[folder], rows, *settings)


def cached_overlaps(
    views: Mapping[str, ReferenceView],
    matcher: Matcher,
    intrinsics: Intrinsics,
    criteria: CriteriaSettings,
    min_shared: int,
    max_points: int,
    cache: Cache,
    views_key: Any,
    method: str,
    neighbours: int,
    spread: Spread | None = None,
    strongest: int = 0,
    length: int = 0,
    reprojection_px: float = 0.0,
) -> Overlaps:
    """:func:`overlaps`, from the cache when the views and settings are the same (the
    method too, as ``auto`` resolves it for these views: another method may miss an edge
    this one finds)."""
    method = resolve(method, len(views))
    index = [method] if method == "all_pairs" else [method, neighbours]
    if method == "flann" and length > 0:
        index.append(["shortlist", length])
    if strongest > 0:
        index.append(["strongest", strongest])
    if reprojection_px > 0:
        index.append(["reprojection_px", float(reprojection_px)])
    key = digest(FORMAT, views_key, sorted(views), criteria, min_shared, max_points, index)

    def build(tmp: Path) -> None:
        overlaps(
            views,
            matcher,
            intrinsics,
            criteria,
            min_shared,
            max_points,
            method,
            neighbours,
            spread,
            strongest,
            length,
            reprojection_px,
        ).save(tmp)

    return cache.get_or_build("graphs", key, ".npz", build, Overlaps.load)


class ViewGraph:
    """Views, weighted directed edges, and shortest paths to one goal view."""

    def __init__(
        self,
        overlaps: Overlaps,
        costs: np.ndarray,
        goal: str,
        success: np.ndarray | None = None,
        alias_px: float = 0.0,
    ):
        """``alias_px`` > 0: an overlap whose matches the taught geometry puts a median of
        more than this many pixels off (:attr:`Overlaps.reprojection`) is no edge: the views
        share repeated texture, not a part of the scene (``graph.alias_px``)."""
        self.ids = overlaps.ids
        self.shared = overlaps.shared
        self.goal = goal
        if success is None:
            success = np.where(np.isfinite(costs), 1.0, 0.0)
        #: every candidate edge (i, j) -> (shared, estimated success, cost), also those the
        #: estimator ruled out (infinite cost): what the scene diagnostics show
        self.estimates: dict[tuple[str, str], tuple[int, float, float]] = {}
        #: every candidate edge (i, j) -> the median reprojection of its matches by the taught
        #: geometry, pixels (NaN: not known), for the scene diagnostics
        self.reprojection: dict[tuple[str, str], float] = {}
        #: the candidate edges left out as repeated texture (``alias_px``)
        self.aliases: set[tuple[str, str]] = set()
        g = nx.DiGraph()
        g.add_nodes_from(self.ids)
        repeated = overlaps.repeated_texture(alias_px)
        for (i, j), cost, p, px, alias in zip(
            overlaps.edges, costs, success, overlaps.reprojection, repeated, strict=True
        ):
            a, b = self.ids[i], self.ids[j]
            shared = int(overlaps.shared[i, j])
            self.estimates[a, b] = (shared, float(p), float(cost))
            self.reprojection[a, b] = float(px)
            if not np.isfinite(cost):
                continue  # the estimator says this transition does not converge
            if alias:
                self.aliases.add((a, b))
                continue
            g.add_edge(a, b, cost=float(max(cost, 1e-3)), shared=shared)
        self.g = g
        self._dijkstra()

    def _dijkstra(self) -> None:
        """Dijkstra from the goal on the reversed graph: every view's cost-to-go and path."""
        reverse = self.g.reverse(copy=False)
        dist, paths = nx.single_source_dijkstra(reverse, self.goal, weight="cost")
        self.cost_to_go: dict[str, float] = {v: float(d) for v, d in dist.items()}
        self._paths = {v: list(reversed(p)) for v, p in paths.items()}

    def forbid(self, a: str, b: str) -> None:
        """The transition from ``a`` to ``b`` failed: no edge there any more; re-plan."""
        if self.g.has_edge(a, b):
            self.g.remove_edge(a, b)
            self._dijkstra()

    def learn(self, a: str, b: str, iterations: float) -> None:
        """The transition from ``a`` to ``b`` took ``iterations``: that is its cost now (an
        edge the estimator had ruled out is added); re-plan."""
        if a == b or a not in self.g or b not in self.g:
            return
        shared = int(self.shared[self.ids.index(a), self.ids.index(b)])
        self.g.add_edge(a, b, cost=float(max(iterations, 1e-3)), shared=shared)
        self._dijkstra()

    def reachable(self, view: str) -> bool:
        return view in self.cost_to_go

    def reachable_without(self, a: str, b: str) -> bool:
        """Whether the goal stays reachable from ``a`` without the edge ``a -> b``."""
        if a not in self.g or self.goal not in self.g:
            return False
        return nx.has_path(nx.restricted_view(self.g, [], [(a, b)]), a, self.goal)

    def path(self, view: str) -> list[str]:
        """The cheapest path from ``view`` to the goal (both included)."""
        if view not in self._paths:
            raise KeyError(f"no path from {view} to {self.goal}")
        return list(self._paths[view])

    def hops(self, view: str) -> int:
        """Edges on the cheapest path from ``view`` to the goal."""
        return len(self._paths[view]) - 1

    def neighbours(self, view: str) -> list[str]:
        return sorted(set(self.g.successors(view)) | set(self.g.predecessors(view)))

    def neighbourhood(self, view: str, radius: int) -> list[str]:
        """Views within ``radius`` edges of ``view`` (itself included); radius 0: all views."""
        if radius <= 0:
            return list(self.ids)
        reach = nx.single_source_shortest_path_length(
            self.g.to_undirected(as_view=True), view, cutoff=radius
        )
        return [v for v in self.ids if v in reach]

    def edge_cost(self, a: str, b: str) -> float:
        return float(self.g.edges[a, b]["cost"])

    def n_edges(self) -> int:
        return self.g.number_of_edges()


def edge_estimates(
    overlaps: Overlaps,
    estimator: Estimator,
    views: Mapping[str, ReferenceView],
    state_at: Any,
    block: range | None = None,
) -> Estimate:
    """The estimate of every directed edge (or of the edges numbered ``block``, a shard of
    them: :mod:`framework.shards`), in one batch (its expected iterations are the edge's cost).
    ``state_at(view)`` gives the simulator state at a view's pose (only estimators that
    simulate use it)."""
    part = slice(None) if block is None else slice(block.start, block.stop)
    edges = overlaps.edges[part]
    if len(edges) == 0:
        return Estimate(np.zeros(0), np.zeros(0))
    ids = overlaps.ids
    starts = [Start(state_at(views[ids[i]]), ids[j]) for i, j in edges]
    return checked(
        estimator.estimate(overlaps.f[part], overlaps.c[part], starts), len(edges), estimator
    )
