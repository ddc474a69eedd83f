"""Teach-in: reference views with their features and interaction matrices.

For every reference view the camera is placed at the view's pose, the image and its features
are stored, and the interaction matrix of the moments is estimated by small camera motions
about the pose (:func:`framework.control.estimate_interaction`). Views are cached under
``runs/cache/views/``, keyed by every setting that changes them.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from framework.cache import Cache, digest
from framework.control import ControlSettings, estimate_interaction
from framework.extractor import Extractor
from framework.geometry import apply_twist
from framework.matching import Matcher
from framework.moments import feature_error
from framework.simulator import Simulator
from framework.types import Features, GridView, ReferenceView

FORMAT = 1


def teach_view(
    sim: Simulator,
    extractor: Extractor,
    matcher: Matcher,
    view: GridView,
    control: ControlSettings,
    max_points: int,
) -> ReferenceView:
    """Capture one reference view and estimate its interaction matrix."""
    sim.set_pose(view.pose)
    frame = sim.render()
    features = extractor.detect(frame)

    def measure(twist: np.ndarray) -> np.ndarray | None:
        sim.set_pose(apply_twist(view.pose, twist))
        matched = matcher.match(features, extractor.detect(sim.render()))
        return feature_error(matched, max_points) if len(matched) >= 3 else None

    wd = sim.working_distance
    try:
        L = estimate_interaction(
            measure, control.probe_translation * wd, np.radians(control.probe_rotation_deg)
        )
    except RuntimeError:
        L = np.full((6, 6), np.nan)  # too few features to servo to this view
    sim.set_pose(view.pose)
    return ReferenceView(view.id, view.pose.copy(), frame.image, features, L)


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
        )


def load_view(path: Path) -> ReferenceView:
    with np.load(path) as z:
        if int(z["format"]) != FORMAT:
            raise ValueError(f"{path}: view format {int(z['format'])}, expected {FORMAT}")
        features = Features(z["positions"], z["angles"], z["scales"], z["descriptors"])
        return ReferenceView(str(z["id"]), z["pose"], z["image"], features, z["interaction"])


def teach(
    sim: Simulator,
    extractor: Extractor,
    matcher: Matcher,
    grid_views: Iterable[GridView],
    control: ControlSettings,
    max_points: int,
    cache: Cache,
    settings_key: dict[str, Any],
) -> dict[str, ReferenceView]:
    """Reference views for ``grid_views``, from the cache where their settings match."""
    grid_views = list(grid_views)
    out: dict[str, ReferenceView] = {}
    saved = sim.save_state()
    bar = tqdm(grid_views, desc="teach-in", unit="view", disable=len(grid_views) < 4)
    for gv in bar:
        key = digest(FORMAT, settings_key, gv.id, np.round(gv.pose, 9).tolist())

        def build(tmp: Path, gv: GridView = gv) -> None:
            save_view(tmp, teach_view(sim, extractor, matcher, gv, control, max_points))

        out[gv.id] = cache.get_or_build("views", key, ".npz", build, load_view)
    sim.restore_state(saved)
    return out
