"""The PyBullet globe backend renders the same scene as the analytic ``globe`` backend."""

from __future__ import annotations

import cv2
import numpy as np
import pybullet as p
import pytest
from scipy.spatial.transform import Rotation

from framework.geometry import apply_twist, make_pose
from plugins.simulators import globe_scene
from plugins.simulators.globe import GlobeSimulator
from plugins.simulators.globe_pybullet import GlobePyBulletSimulator, sphere_obj
from plugins.simulators.globe_scene import GlobeConfig

# Measured at 320x240 with Blue Marble: mask agreement >= 99.95 %, grey difference <= 2.7
# (north pole) on correct poses; >= 12.9 for a view turned 20 degrees in longitude.
MIN_MASK_AGREEMENT = 0.98
MAX_GREY_DIFF = 8.0

CFG = GlobeConfig()


def _oblique() -> np.ndarray:
    """Off-grid: shifted and tilted away from a view of the Indian Ocean, limb in view."""
    offset = make_pose(Rotation.from_rotvec([0.1, -0.2, 0.15]).as_matrix(), [0.25, -0.1, 0.3])
    return globe_scene.view_pose(CFG, -20.0, 100.0) @ offset


POSES = {
    "lat30_lon15": globe_scene.view_pose(CFG, 30.0, 15.0),
    "north_pole": globe_scene.view_pose(CFG, 90.0, 0.0),
    "seam": globe_scene.view_pose(CFG, -10.0, 180.0),
    "oblique": _oblique(),
}


@pytest.fixture(scope="module")
def sims(tmp_path_factory):
    cache = tmp_path_factory.mktemp("cache")
    analytic = GlobeSimulator(CFG, cache)
    bullet = GlobePyBulletSimulator(CFG, cache)
    yield analytic, bullet
    bullet.close()


def _render(sim, pose):
    sim.set_pose(pose)
    return sim.render()


def _compare(a, b) -> tuple[float, float]:
    """Mask agreement (fraction of pixels) and mean absolute grey difference inside both."""
    agreement = float(np.mean(a.mask == b.mask))
    both = a.mask & b.mask
    grey_a = cv2.cvtColor(a.image, cv2.COLOR_RGB2GRAY).astype(float)
    grey_b = cv2.cvtColor(np.ascontiguousarray(b.image), cv2.COLOR_RGB2GRAY).astype(float)
    return agreement, float(np.abs(grey_a - grey_b)[both].mean())


def _turned(pose: np.ndarray, lon_deg: float) -> np.ndarray:
    """The pose carried round the polar axis by ``lon_deg`` (also turns the pole views)."""
    turn = Rotation.from_euler("z", lon_deg, degrees=True).as_matrix()
    return make_pose(turn, np.zeros(3)) @ pose


@pytest.mark.parametrize("name", list(POSES))
def test_backends_render_alike(sims, name):
    analytic, bullet = sims
    pose = POSES[name]
    ref = _render(analytic, pose)
    frame = _render(bullet, pose)
    assert frame.image.shape == (CFG.height, CFG.width, 3) and frame.image.dtype == np.uint8
    assert frame.mask.shape == (CFG.height, CFG.width) and frame.mask.dtype == bool
    assert frame.mask.sum() > 0.2 * frame.mask.size
    assert not frame.image[~frame.mask].any()  # black background

    agreement, grey = _compare(ref, frame)
    assert agreement >= MIN_MASK_AGREEMENT
    assert grey < MAX_GREY_DIFF

    # The same comparison fails for a wrong view or a mirrored texture.
    _, wrong = _compare(_render(analytic, _turned(pose, 20.0)), frame)
    assert wrong > MAX_GREY_DIFF and wrong > 3.0 * grey
    mirrored = type(frame)(frame.image[:, ::-1], frame.mask[:, ::-1])
    if np.mean(mirrored.mask == ref.mask) >= MIN_MASK_AGREEMENT:
        assert _compare(ref, mirrored)[1] > MAX_GREY_DIFF


def test_principal_point(sims):
    """Looking at the centre, the silhouette is centred on (cx, cy) as in ``globe``."""
    _, bullet = sims
    K = bullet.intrinsics
    mask = _render(bullet, POSES["lat30_lon15"]).mask
    v, u = np.nonzero(mask)
    assert abs(u.mean() - K.cx) < 0.05 and abs(v.mean() - K.cy) < 0.05


def test_interface_matches_globe(sims):
    analytic, bullet = sims
    assert bullet.intrinsics == analytic.intrinsics
    assert bullet.working_distance == analytic.working_distance
    assert bullet.scene_description() == analytic.scene_description()
    assert [v.id for v in bullet.reference_grid()] == [v.id for v in analytic.reference_grid()]
    assert bullet.named_poses().keys() == analytic.named_poses().keys()


def test_apply_twist(sims):
    _, bullet = sims
    pose = POSES["oblique"]
    twist = np.array([0.02, -0.01, 0.05, 0.01, 0.03, -0.02])
    bullet.set_pose(pose)
    bullet.apply_twist(twist, dt=0.5)
    np.testing.assert_allclose(bullet.get_pose(), apply_twist(pose, twist, 0.5), atol=1e-12)
    state = bullet.save_state()
    bullet.set_pose(POSES["north_pole"])
    bullet.restore_state(state)
    np.testing.assert_allclose(bullet.get_pose(), apply_twist(pose, twist, 0.5), atol=1e-12)


def test_cache_and_close(tmp_path):
    assert sphere_obj(16, 8) == sphere_obj(16, 8)
    sim = GlobePyBulletSimulator(GlobeConfig(width=64, height=48), tmp_path)
    meshes = sorted(f.name for f in (tmp_path / "meshes").iterdir() if f.suffix != ".lock")
    assert len(meshes) == 2 and meshes[0].endswith(".png") and meshes[1].endswith(".obj")

    client = sim.client_id
    assert p.getConnectionInfo(physicsClientId=client)["isConnected"] == 1
    sim.close()
    assert p.getConnectionInfo(physicsClientId=client)["isConnected"] == 0
    sim.close()  # idempotent
    with pytest.raises(RuntimeError):
        sim.render()
