"""Feature extraction and matching on rendered globe images."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from framework.geometry import apply_twist
from framework.matching import Matcher, MatcherSettings
from framework.types import Frame


@pytest.mark.parametrize("name", ["sift", "orb"])
def test_orientation_is_in_the_image_frame(scene, name):
    """Rotating the image by +20 degrees on screen (counter-clockwise) turns every keypoint by
    -20 degrees in the image frame (x right, y down)."""
    registry, sim = scene
    extractor = registry.create("extractor", {"name": name})
    image = sim.render().image
    rotated = cv2.warpAffine(image, cv2.getRotationMatrix2D((159.5, 119.5), 20, 1.0), (320, 240))
    a, b = extractor.detect(Frame(image)), extractor.detect(Frame(rotated))
    pairs = cv2.BFMatcher(extractor.norm, crossCheck=True).match(b.descriptors, a.descriptors)
    turn = [b.angles[m.queryIdx] - a.angles[m.trainIdx] for m in pairs]
    turn = np.degrees((np.array(turn) + np.pi) % (2 * np.pi) - np.pi)
    assert np.median(turn) == pytest.approx(-20.0, abs=1.0)


def test_keypoints_stay_off_the_limb(scene):
    registry, sim = scene
    frame = sim.render()
    features = registry.create("extractor", {"name": "sift"}).detect(frame)
    inside = cv2.erode(frame.mask.astype(np.uint8), np.ones((11, 11), np.uint8)).astype(bool)
    u, v = np.round(features.positions).astype(int).T
    assert len(features) > 200
    assert inside[v, u].mean() > 0.99


def test_matching_small_motion_keeps_one_match_per_reference_keypoint(scene):
    registry, sim = scene
    extractor = registry.create("extractor", {"name": "sift"})
    matcher = Matcher(extractor.norm, sim.intrinsics, MatcherSettings())
    pose = sim.get_pose()
    reference = extractor.detect(sim.render())
    sim.set_pose(apply_twist(pose, np.array([0.05, 0.0, 0.05, 0.0, 0.02, 0.03])))
    matched = matcher.match(reference, extractor.detect(sim.render()))
    sim.set_pose(pose)
    assert len(matched) > 150
    assert len(np.unique(matched.ref_index)) == len(matched)
    # matched positions are normalised coordinates, consistent with the reference features
    K = sim.intrinsics
    np.testing.assert_allclose(
        matched.ref_positions[:, 0] * K.fx + K.cx, reference.positions[matched.ref_index, 0]
    )


def test_unrelated_views_share_almost_nothing(scene):
    registry, sim = scene
    extractor = registry.create("extractor", {"name": "sift"})
    matcher = Matcher(extractor.norm, sim.intrinsics, MatcherSettings())
    grid = {v.id: v.pose for v in sim.reference_grid()}
    sim.set_pose(grid["lat+30_lon+015"])
    africa = extractor.detect(sim.render())
    sim.set_pose(grid["lat+30_lon-165"])
    pacific = extractor.detect(sim.render())
    assert len(matcher.match(africa, pacific)) < 15
