"""Depths of the reference keypoints, triangulated at teach-in from the probe images: exact on
a constructed scene, and against the scene's true depth on the rendered globe and
semi-cylinder."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import compose_config
from scipy.spatial.transform import Rotation

from framework.depth import Sighting, triangulate
from framework.geometry import make_pose
from framework.rig import Rig
from framework.schema import validate
from framework.teach_in import teach_view


def test_exact_sightings_of_a_plane_give_its_depths():
    """A tilted plane seen from probes that translate and rotate: every depth exact (the plane
    fit of the smoothing is exact on a plane); the pure rotations give no row."""
    rng = np.random.default_rng(0)
    xy = rng.uniform(-0.4, 0.4, (120, 2))
    depth = 2.0 + 0.5 * xy[:, 0] - 0.3 * xy[:, 1]  # a plane, in normalised coordinates
    points = np.column_stack((xy * depth[:, None], depth))
    sightings = []
    for twist in np.vstack((0.08 * np.eye(6)[:3], -0.08 * np.eye(6)[:3], 0.05 * np.eye(6)[3:])):
        rel = make_pose(Rotation.from_rotvec(twist[3:]).as_matrix(), twist[:3])
        local = (np.linalg.inv(rel) @ np.column_stack((points, np.ones(120))).T).T[:, :3]
        sightings.append(Sighting(rel, np.arange(120), local[:, :2] / local[:, 2:3]))
    depths, found = triangulate(xy, sightings, working_distance=2.0)
    assert found.all()
    np.testing.assert_allclose(depths, depth, rtol=1e-9)
    # only rotations: nothing to triangulate, every depth is the working distance
    depths, found = triangulate(xy, sightings[6:], working_distance=2.0)
    assert not found.any() and np.all(depths == 2.0)


def true_depths(cfg, sim, view) -> np.ndarray:
    """Depth along the optical axis of each keypoint's ray to the scene's surface."""
    b = np.column_stack(
        (sim.intrinsics.normalise(view.features.positions), np.ones(len(view.features)))
    )
    d = b @ view.pose[:3, :3].T  # world direction with unit optical-axis component
    eye = view.pose[:3, 3]
    if cfg.simulator["name"] == "globe":  # the sphere |p| = r, nearest hit
        a, h, c = (d * d).sum(1), d @ eye, eye @ eye - sim.cfg.radius**2
        return (-h - np.sqrt(h * h - a * c)) / a
    from plugins.simulators.cylinder import radius  # inside the wall x^2 + y^2 = r^2

    r = radius(sim.cfg)
    a, h, c = (d[:, :2] ** 2).sum(1), d[:, :2] @ eye[:2], eye[:2] @ eye[:2] - r * r
    return (-h + np.sqrt(h * h - a * c)) / a


@pytest.mark.parametrize(
    ("overrides", "views", "median_tol", "p90_tol", "min_r"),
    [
        # globe: 1.75 radii off the surface, depths 1.75-2.16 across the image
        (["simulator.lat_step_deg=30", "simulator.lon_step_deg=30"], [0, 20, 40], 0.01, 0.03, 0.9),
        # the arm's camera 0.2 m from the concave wall (depths 0.19-0.20): the arm's four probe
        # motions mix rotation into every translation, fewer rows per keypoint
        (
            ["simulator=cylinder", "simulator.columns=3", "simulator.rows=2"],
            [0, 4],
            0.02,
            0.04,
            0.7,
        ),
    ],
    ids=["globe", "cylinder"],
)
def test_triangulated_depths_match_the_scene(
    cache_dir, overrides, views, median_tol, p90_tol, min_r
):
    cfg = validate(compose_config([f"cache_dir={cache_dir}", *overrides]))
    with Rig.build(cfg) as rig:
        grid = rig.sim.reference_grid()
        for index in views:
            view = teach_view(
                rig.sim, rig.extractor, rig.matcher, grid[index], cfg.teach, rig.max_points
            )
            truth = true_depths(cfg, rig.sim, view)
            rel = np.abs(view.depths - truth) / truth
            # what the working distance alone would give (no triangulation)
            flat = np.abs(rig.sim.working_distance - truth) / truth
            assert len(view.features) > 50
            assert np.median(rel) < median_tol, grid[index].id
            assert np.percentile(rel, 90) < p90_tol, grid[index].id
            # the variation of depth across the image is there (what point IBVS needs)
            assert np.percentile(rel, 90) < 0.5 * np.percentile(flat, 90), grid[index].id
            assert np.corrcoef(view.depths, truth)[0, 1] > min_r, grid[index].id
