"""Teach-in: reference views with their features, interaction matrices and keypoint depths.

For every reference view the camera is placed at the view's pose, the image and its features
are stored, the interaction matrix of the moments is estimated by small camera motions about
the pose (:func:`framework.interaction.estimate_interaction`) and the keypoints' depths are
triangulated from the same probe images (:mod:`framework.depth`). Views are cached under
``runs/cache/views/``, keyed by every setting that changes them.
"""

from __future__ import annotations

import logging
import os
import random
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial.transform import Rotation

from framework.cache import Cache, check_slot, digest, load_checked
from framework.depth import Sighting, triangulate
from framework.extractor import Extractor
from framework.interaction import estimate_interaction
from framework.matching import Matcher
from framework.moments import feature_error
from framework.schema import TeachConfig
from framework.simulator import Simulator
from framework.types import Features, GridView, ReferenceView
from framework.workers import parallel_map

if TYPE_CHECKING:
    from framework.rig import Rig

log = logging.getLogger(__name__)
FORMAT = 2


def relative_twist(reference: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """The camera motion from ``reference`` to ``pose`` as a twist in the reference camera's
    frame, the inverse of :func:`framework.geometry.twist_to_transform` (translation, rotation
    vector)."""
    rel = np.linalg.inv(reference) @ pose
    return np.concatenate((rel[:3, 3], Rotation.from_matrix(rel[:3, :3]).as_rotvec()))


def teach_view(
    sim: Simulator,
    extractor: Extractor,
    matcher: Matcher,
    view: GridView,
    teach: TeachConfig,
    max_points: int,
) -> ReferenceView:
    """Capture one reference view, estimate its interaction matrix and triangulate the depths
    of its keypoints.

    The camera is placed at the view (a robot: the configuration nearest it) and probed, from
    there, along the motions it can make (:meth:`Simulator.twist_basis`) with
    :meth:`Simulator.apply_twist`, as a robot would move; the motion each probe really
    produced is read back from the camera pose and goes into the fit. For a free camera the
    probes are the six axes and the fit is the plain central difference. The same probe
    images, with the motions that produced them, triangulate the depths
    (:func:`framework.depth.triangulate`).
    """
    sim.set_pose(view.pose)
    pose = sim.get_pose()
    state = sim.save_state()
    basis = sim.twist_basis()
    frame = sim.render()
    features = extractor.detect(frame)
    sightings: list[Sighting] = []

    def measure(twist: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        sim.restore_state(state)
        sim.apply_twist(twist)
        rel = np.linalg.inv(pose) @ sim.get_pose()  # the probe camera in the view's frame
        matched = matcher.match(features, extractor.detect(sim.render()))
        sightings.append(Sighting(rel, matched.ref_index, matched.positions))
        produced = relative_twist(pose, sim.get_pose())
        return (feature_error(matched, max_points), produced) if len(matched) >= 3 else None

    wd = sim.working_distance
    try:
        L = estimate_interaction(
            measure,
            teach.probe_translation * wd,
            np.radians(teach.probe_rotation_deg),
            basis,
        )
    except RuntimeError:
        L = np.full((6, 6), np.nan)  # too few features to servo to this view
    sim.restore_state(state)
    depths, _ = triangulate(sim.intrinsics.normalise(features.positions), sightings, wd)
    return ReferenceView(view.id, pose, frame.image, features, L, depths)


def save_view(path: Path, view: ReferenceView) -> None:
    with open(path, "wb") as fh:
        np.savez_compressed(
            fh,
            format=FORMAT,
            id=view.id,
            pose=view.pose,
            image=view.image,
            positions=view.features.positions,
            angles=view.features.angles,
            scales=view.features.scales,
            descriptors=view.features.descriptors,
            interaction=view.interaction,
            depths=np.zeros(0) if view.depths is None else view.depths,
        )


def load_view(path: Path) -> ReferenceView:
    with np.load(path) as z:
        if int(z["format"]) != FORMAT:
            raise ValueError(f"{path}: view format {int(z['format'])}, expected {FORMAT}")
        features = Features(z["positions"], z["angles"], z["scales"], z["descriptors"])
        depths = z["depths"] if z["depths"].size else None
        return ReferenceView(
            str(z["id"]), z["pose"], z["image"], features, z["interaction"], depths
        )


def _cached(path: Path) -> ReferenceView | None:
    """The cached view in ``path``, or ``None`` when there is none, it is not the file that was
    built (its checksum) or it does not load: then it is taught again (one warning)."""
    check_slot(path)
    view = load_checked(path, load_view)
    if view is None:  # taught again below (warned once: the file goes)
        path.unlink(missing_ok=True)
    return view


def _teach_into_cache(rig: Rig, job: tuple[Path, GridView]) -> Path:
    path, gv = job

    def build(tmp: Path) -> None:
        view = teach_view(rig.sim, rig.extractor, rig.matcher, gv, rig.cfg.teach, rig.max_points)
        save_view(tmp, view)

    cache = Cache(path.parent.parent)
    cache.get_or_build(path.parent.name, path.stem, path.suffix, build, lambda p: p)
    return path


def _taught(
    rig: Rig, grid_views: Iterable[GridView], cache: Cache, workers: int
) -> tuple[dict[str, Path], dict[str, ReferenceView]]:
    """The cache files of ``grid_views`` (teaching the missing ones in ``workers`` processes),
    and the views that were already cached, as loaded to check them."""
    key = rig.view_key()
    jobs = [
        (cache.path("views", digest(FORMAT, key, gv.id, np.round(gv.pose, 9).tolist()), ".npz"), gv)
        for gv in grid_views
    ]
    loaded = {gv.id: view for path, gv in jobs if (view := _cached(path)) is not None}
    missing = [job for job in jobs if job[1].id not in loaded]
    # Parallel jobs teaching the same grid take the missing views in different orders, so
    # they share the work instead of queueing on the same view's lock (each view is still
    # built once, under its lock).
    random.Random(os.getpid()).shuffle(missing)
    if missing:
        saved = rig.sim.save_state()
        parallel_map(rig.cfg, _teach_into_cache, missing, workers, "teach-in", rig=rig)
        rig.sim.restore_state(saved)
    return {gv.id: path for path, gv in jobs}, loaded


def teach_paths(
    rig: Rig,
    grid_views: Iterable[GridView],
    cache: Cache,
    workers: int = 1,
) -> dict[str, Path]:
    """Cache files of the reference views for ``grid_views``, teaching (in ``workers``
    processes) those the cache has none for with the rig's settings; in the order given."""
    return _taught(rig, grid_views, cache, workers)[0]


def teach(
    rig: Rig,
    grid_views: Iterable[GridView],
    cache: Cache,
    workers: int = 1,
) -> dict[str, ReferenceView]:
    """The reference views for ``grid_views`` (see :func:`teach_paths`), each file read once."""
    paths, loaded = _taught(rig, grid_views, cache, workers)
    return {vid: loaded[vid] if vid in loaded else load_view(p) for vid, p in paths.items()}
