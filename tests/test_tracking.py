"""``sift_klt``: keypoints followed between SIFT detections keep their identity, their match
to the reference and their scale and orientation; the servo loop still arrives with them."""

from __future__ import annotations

import numpy as np
import pytest

from framework.errors import ConfigError
from framework.loop import Loop, servo_to
from framework.matching import Matcher, MatcherSettings
from framework.registry import load_registry
from framework.schema import TeachConfig
from framework.stop import StopRule
from framework.teach_in import teach_view
from plugins.extractors.sift_klt import local_similarity


def _tracker(registry, **settings):
    return registry.create("extractor", {"name": "sift_klt", **settings})


def _pairs(matched) -> dict[int, np.ndarray]:
    return {int(r): p for r, p in zip(matched.ref_index, matched.positions, strict=True)}


def test_local_similarity_recovers_rotation_and_scale():
    rng = np.random.default_rng(0)
    before = rng.uniform(0, 100, (50, 2))
    turn, zoom = np.radians(7.0), 1.1
    rot = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
    rotation, scale = local_similarity(before, zoom * before @ rot.T + [3.0, -2.0], 8)
    assert np.allclose(rotation, turn) and np.allclose(scale, zoom)


def test_followed_keypoints_are_where_sift_finds_them(scene):
    """Three frames of a small motion later, every followed keypoint that SIFT detects afresh
    (matched to the same reference keypoint) is within a pixel of where tracking put it."""
    registry, sim = scene
    pose = sim.get_pose()
    sift, klt = registry.create("extractor", {"name": "sift"}), _tracker(registry)
    matcher = Matcher(sift.norm, sim.intrinsics, MatcherSettings())
    reference = sift.detect(sim.render())
    first = klt.follow(sim.render())
    for _ in range(3):
        sim.apply_twist(np.array([0.02, 0.01, 0.01, 0.0, 0.004, 0.006]))
        followed = klt.follow(sim.render())
    fresh = sift.detect(sim.render())
    sim.set_pose(pose)
    assert followed.tracks.generation == first.tracks.generation  # no detection in between
    tracked, detected = (
        _pairs(matcher.match(reference, followed)),
        _pairs(matcher.match(reference, fresh)),
    )
    common = sorted(set(tracked) & set(detected))
    assert len(common) > 100
    gap = np.array([tracked[r] - detected[r] for r in common]) * sim.intrinsics.fx
    assert np.median(np.linalg.norm(gap, axis=1)) < 0.5


@pytest.mark.parametrize(
    ("twist", "turn_deg", "zoom"),
    [
        (np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.02]), np.degrees(0.02), 1.0),  # roll
        (np.array([0.0, 0.0, 0.06, 0.0, 0.0, 0.0]), 0.0, None),  # approach
    ],
)
def test_scale_and_orientation_follow_the_motion(scene, twist, turn_deg, zoom):
    """Followed keypoints turn with a roll of the camera and grow as it approaches, as much as
    SIFT's fresh detections of the same points do."""
    registry, sim = scene
    pose = sim.get_pose()
    sift, klt = registry.create("extractor", {"name": "sift"}), _tracker(registry)
    matcher = Matcher(sift.norm, sim.intrinsics, MatcherSettings())
    reference = klt.follow(sim.render())
    sim.apply_twist(twist)
    followed = klt.follow(sim.render())
    fresh = sift.detect(sim.render())
    sim.set_pose(pose)
    keep = followed.tracks.ids
    turned = np.degrees(np.median(followed.angles - reference.angles[keep]))
    grown = np.median(followed.scales / reference.scales[keep])
    detected = matcher.match(reference, fresh)
    sift_grown = np.median(detected.scales / detected.ref_scales)
    assert turned == pytest.approx(-turn_deg, abs=0.2)  # image frame: a roll turns it back
    assert grown == pytest.approx(zoom or sift_grown, rel=0.03)
    if zoom is None:
        assert grown > 1.02  # the approach really grows the keypoints


def test_a_followed_frame_keeps_its_detection_matches(scene):
    registry, sim = scene
    klt = _tracker(registry)
    matcher = Matcher(klt.norm, sim.intrinsics, MatcherSettings())
    pose = sim.get_pose()
    reference = klt.detect(sim.render())
    sim.apply_twist(np.array([0.03, 0.0, 0.0, 0.0, 0.0, 0.0]))
    at_detection = _pairs(matcher.match(reference, klt.follow(sim.render())))
    ref_of_track = dict(zip(klt._features.tracks.ids, range(len(klt._features)), strict=True))
    sim.apply_twist(np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.0]))
    followed = klt.follow(sim.render())
    kept = matcher.match(reference, followed)
    sim.set_pose(pose)
    assert len(kept) > 0.8 * len(at_detection)
    assert set(_pairs(kept)) <= set(at_detection)
    assert all(i in ref_of_track for i in followed.tracks.ids)


def test_detects_again_on_schedule_on_restart_and_after_a_jump(scene):
    registry, sim = scene
    klt = _tracker(registry, detect_every=3)
    pose = sim.get_pose()
    generations = []
    for _ in range(7):
        generations.append(klt.follow(sim.render()).tracks.generation)
        sim.apply_twist(np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.0]))
    assert [g - generations[0] for g in generations] == [0, 0, 0, 1, 1, 1, 2]
    klt.restart()
    assert klt.follow(sim.render()).tracks.generation == generations[-1] + 1
    sim.set_pose(next(v.pose for v in sim.reference_grid() if v.id == "lat-30_lon+120"))
    jumped = klt.follow(sim.render())  # nothing of the last frame is here: detect
    sim.set_pose(pose)
    assert jumped.tracks.generation == generations[-1] + 2
    assert len(jumped) > 200


def test_a_transition_arrives_with_tracking(scene):
    """Two neighbouring globe views: the servo loop with sift_klt arrives as with SIFT."""
    registry, sim = scene
    klt = _tracker(registry)
    matcher = Matcher(klt.norm, sim.intrinsics, MatcherSettings())
    grid = {v.id: v for v in sim.reference_grid()}
    view = teach_view(sim, klt, matcher, grid["lat+30_lon+030"], TeachConfig(), 200)
    spec, settings = registry.settings("controller", {"name": "epipolar"})
    controller = spec.factory(
        settings, working_distance=sim.working_distance, intrinsics=sim.intrinsics
    )
    loop = Loop(sim, klt, matcher, controller)
    sim.set_pose(grid["lat+30_lon+015"].pose)
    arrival = servo_to(loop, view, StopRule(), 120)
    assert arrival.status == "converged", arrival
    assert min(arrival.matches) >= 20


@pytest.mark.parametrize(
    ("key", "value"), [("detect_every", 0), ("min_kept", 1.5), ("forward_backward_px", 0.0)]
)
def test_bad_tracker_settings_name_the_key(key, value):
    with pytest.raises(ConfigError, match=f"extractor.{key}"):
        load_registry().create("extractor", {"name": "sift_klt", key: value})
