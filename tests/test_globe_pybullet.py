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
    """The two backends are one scene: the same camera, and the same reference views where
    the configuration puts them (at ``distance``, looking at the centre, on the grid)."""
    analytic, bullet = sims
    K = bullet.intrinsics
    assert (K.width, K.height) == (CFG.width, CFG.height)
    assert K.fx == pytest.approx(0.5 * CFG.width / np.tan(np.radians(CFG.hfov_deg) / 2))
    assert K == analytic.intrinsics
    assert bullet.working_distance == pytest.approx(CFG.distance - CFG.radius)
    grid, other = bullet.reference_grid(), analytic.reference_grid()
    assert [v.id for v in grid] == [v.id for v in other]
    lats = sorted({round(float(np.degrees(np.arcsin(v.pose[2, 3] / CFG.distance)))) for v in grid})
    assert lats[0] == -90 and lats[-1] == 90 and len(grid) > 20
    for view, same in zip(grid, other, strict=True):
        np.testing.assert_allclose(view.pose, same.pose, atol=1e-12)
        centre = view.pose[:3, 3]
        assert np.linalg.norm(centre) == pytest.approx(CFG.distance)
        np.testing.assert_allclose(view.pose[:3, 2], -centre / CFG.distance, atol=1e-9)
    for name, pose in bullet.named_poses().items():
        np.testing.assert_allclose(pose, analytic.named_poses()[name], atol=1e-12)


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


def test_the_sphere_mesh_is_a_closed_unit_sphere_with_its_texture_laid_on():
    """Every vertex on the unit sphere with its outward normal; texture u along longitude
    (kept below 1, TinyRenderer wraps it), v from the north pole (top) down; every triangle
    indexes a vertex and faces outward; the seam duplicated, each pole one vertex a column."""
    n_lon, n_lat = 16, 8
    lines = sphere_obj(n_lon, n_lat).splitlines()
    v = np.array([[float(x) for x in ln.split()[1:]] for ln in lines if ln.startswith("v ")])
    vt = np.array([[float(x) for x in ln.split()[1:]] for ln in lines if ln.startswith("vt ")])
    vn = np.array([[float(x) for x in ln.split()[1:]] for ln in lines if ln.startswith("vn ")])
    faces = [[int(c.split("/")[0]) for c in ln.split()[1:]] for ln in lines if ln.startswith("f ")]
    assert len(v) == len(vt) == len(vn) == 2 * n_lon + (n_lat - 1) * (n_lon + 1)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-6)
    np.testing.assert_allclose(vn, v, atol=1e-6)
    assert (vt >= 0).all() and (vt < 1).all()
    north = v[:, 2] > 0.999
    assert north.sum() == n_lon and (vt[north, 1] > 0.99).all()
    assert len(faces) == 2 * n_lon * (n_lat - 1)
    for tri in faces:
        a, b, c = v[np.array(tri) - 1]
        assert np.dot(np.cross(b - a, c - a), a + b + c) > 0  # counter-clockwise from outside


def test_cache_and_close(tmp_path):
    sim = GlobePyBulletSimulator(GlobeConfig(width=64, height=48), tmp_path)
    meshes = sorted(
        f.name for f in (tmp_path / "meshes").iterdir() if f.suffix not in (".lock", ".sha256")
    )
    assert len(meshes) == 2 and meshes[0].endswith(".png") and meshes[1].endswith(".obj")

    client = sim.client_id
    assert p.getConnectionInfo(physicsClientId=client)["isConnected"] == 1
    sim.close()
    assert p.getConnectionInfo(physicsClientId=client)["isConnected"] == 0
    sim.close()  # idempotent
    with pytest.raises(RuntimeError):
        sim.render()
