"""The semi-cylinder scene with the 5-DOF arm (paper, section IV-B): the URDF and its
kinematics, the panorama, the rendered wall, and a short servo run."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from rerun.chunk import RrdReader

from framework.errors import ConfigError
from framework.geometry import apply_twist
from framework.teach_in import relative_twist
from plugins.simulators import panorama
from plugins.simulators.cylinder import CylinderConfig, CylinderSimulator, radius, wall_obj

#: end to end through real runs: `make test-fast` leaves them out
pytestmark = pytest.mark.slow

SMALL_PANORAMA = panorama.PanoramaSpec(width=900, height=200, seed=3)


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    cache = tmp_path_factory.mktemp("cylinder_cache")
    s = CylinderSimulator(CylinderConfig(), cache)
    yield s
    s.close()


@pytest.fixture(scope="module")
def sim5(tmp_path_factory):
    """The arm with all five joints in the control (``keep_level=False``)."""
    cache = tmp_path_factory.mktemp("cylinder_cache5")
    s = CylinderSimulator(CylinderConfig(keep_level=False), cache)
    yield s
    s.close()


def elevation(pose: np.ndarray) -> float:
    """Elevation of the optical axis, radians."""
    return float(np.arcsin(np.clip(pose[2, 2], -1.0, 1.0)))


def test_urdf_forward_kinematics_put_the_camera_where_the_grid_expects(sim):
    cfg = sim.cfg
    grid = sim.reference_grid()
    assert len(grid) == cfg.rows * cfg.columns == 90
    assert (grid[0].id, grid[-1].id) == ("r0_c00", "r5_c14")
    lower, upper = sim.joint_limits
    r = radius(cfg)
    for view in grid:
        sim.set_pose(view.pose)
        q = sim.joint_positions
        assert np.all(q >= lower) and np.all(q <= upper)
        pose = sim.get_pose()
        np.testing.assert_allclose(pose, view.pose, atol=1e-6)
        # square to the wall, `distance` in front of it, image up along the axis
        eye, forward = pose[:3, 3], pose[:3, 2]
        assert np.hypot(eye[0], eye[1]) == pytest.approx(r - cfg.distance, abs=1e-6)
        np.testing.assert_allclose(forward, [*eye[:2] / np.hypot(*eye[:2]), 0.0], atol=1e-6)
        assert pose[2, 1] == pytest.approx(-1.0, abs=1e-6)  # image y (down) = -z
    # Neighbours: 10 degrees apart around the axis, 5 cm apart vertically; column 0 on the
    # left as the camera sees the wall (larger azimuth), row 0 at the top.
    by_id = {v.id: v.pose for v in grid}
    az = {k: np.degrees(np.arctan2(p[1, 3], p[0, 3])) for k, p in by_id.items()}
    assert az["r0_c00"] - az["r0_c01"] == pytest.approx(10.0)
    assert by_id["r0_c00"][2, 3] - by_id["r1_c00"][2, 3] == pytest.approx(0.05)
    # The zero configuration: the arm stretched along +x, camera 0.19 + 0.14 + 0.15 + 0.03 m out
    # at the shoulder height, looking along +x with image x along -y.
    sim.set_joints(np.zeros(5))
    pose = sim.get_pose()
    np.testing.assert_allclose(pose[:3, 3], [0.51, 0.0, 0.2], atol=1e-6)
    np.testing.assert_allclose(pose[:3, :3], [[0, 0, 1], [-1, 0, 0], [0, -1, 0]], atol=1e-6)


@pytest.mark.parametrize("arm", ["sim", "sim5"])
def test_differential_kinematics_follow_a_commanded_twist(arm, request):
    sim = request.getfixturevalue(arm)
    k = 4 if sim.cfg.keep_level else 5
    rng = np.random.default_rng(0)
    for view in sim.reference_grid()[::17]:
        sim.set_pose(view.pose)
        start = sim.get_pose()
        B = sim.twist_basis()
        assert B.shape == (6, k) and np.linalg.matrix_rank(B) == k
        # about the largest motion of one control period (1 cm, 4 degrees)
        twist = B @ rng.normal(scale=0.01, size=k)
        sim.apply_twist(twist)
        produced = relative_twist(start, sim.get_pose())
        scale = np.hypot(
            np.linalg.norm(twist[:3]) / sim.working_distance, np.linalg.norm(twist[3:])
        )
        err = produced - twist
        err_size = np.hypot(np.linalg.norm(err[:3]) / sim.working_distance, np.linalg.norm(err[3:]))
        # the achievable directions turn as the arm moves: a second-order error (about 1%)
        assert err_size < 0.02 * scale
        np.testing.assert_allclose(sim.get_pose(), apply_twist(start, twist), atol=5e-4)


def test_the_level_arm_keeps_the_optical_axis_level(sim):
    """With keep_level the four achievable motions leave the axis' elevation unchanged, and
    any commanded twist, a pitch included, is produced only as far as it keeps the axis level."""
    rng = np.random.default_rng(4)
    sim.set_pose(sim.reference_grid()[20].pose)
    for _ in range(30):
        B = sim.twist_basis()
        pose = sim.get_pose()
        # d(elevation)/dt = omega_world . (z_c x z_world): zero along every basis twist
        omega_world = pose[:3, :3] @ B[3:]
        assert np.abs(np.cross(pose[:3, 2], [0.0, 0.0, 1.0]) @ omega_world).max() < 1e-6
        sim.apply_twist(np.concatenate((rng.normal(scale=0.005, size=3), [0.05, 0.02, 0.03])))
        assert elevation(sim.get_pose()) == pytest.approx(0.0, abs=1e-6)
    pose = sim.random_pose(rng)
    assert elevation(pose) == pytest.approx(0.0, abs=1e-6)


def test_the_missing_degree_of_freedom_is_left_out(sim5):
    sim = sim5
    """A sideways translation with no yaw is not a motion of the arm: it is produced only as
    far as the five joints allow (its least-squares part), never by tearing the camera off."""
    view = sim.reference_grid()[40]
    sim.set_pose(view.pose)
    start = sim.get_pose()
    B = sim.twist_basis()
    W = np.diag([1 / sim.working_distance] * 3 + [1.0] * 3)
    sideways = np.array([0.005, 0, 0, 0, 0, 0])
    best = B @ np.linalg.lstsq(W @ B, W @ sideways, rcond=None)[0]  # what the arm can do
    assert np.linalg.norm(W @ (best - sideways)) > 0.1 * np.linalg.norm(W @ sideways)
    sim.apply_twist(sideways)
    produced = relative_twist(start, sim.get_pose())
    np.testing.assert_allclose(produced, best, atol=2e-4)


def test_joint_limits_are_respected(sim):
    sim.set_pose(sim.reference_grid()[0].pose)
    lower, upper = sim.joint_limits
    for _ in range(40):  # keep pulling the camera back into the arm: the elbow folds to its limit
        sim.apply_twist(np.array([0.0, 0.0, -0.02, 0.0, 0.0, 0.0]))
        q = sim.joint_positions
        assert np.all(q >= lower - 1e-12) and np.all(q <= upper + 1e-12)
    assert np.any(np.isclose(q, lower) | np.isclose(q, upper))


def test_state_round_trip_and_random_poses_are_reachable(sim):
    rng = np.random.default_rng(1)
    pose = sim.random_pose(rng)
    state = sim.save_state()
    sim.set_pose(sim.reference_grid()[5].pose)
    sim.restore_state(state)
    np.testing.assert_allclose(sim.get_pose(), pose, atol=1e-12)
    sim.set_pose(pose)  # reachable: the arm returns to it exactly
    np.testing.assert_allclose(sim.get_pose(), pose, atol=1e-6)


def _expected_view(sim: CylinderSimulator, texture: np.ndarray) -> np.ndarray:
    """Ray-cast the wall from the camera pose and sample the panorama (nearest texel): the
    image the mesh must show, with the texture's left edge at azimuth 180 degrees."""
    K, pose = sim.intrinsics, sim.get_pose()
    u, v = np.meshgrid(np.arange(K.width), np.arange(K.height))
    rays = np.stack(((u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u, dtype=float)), -1)
    d = rays.reshape(-1, 3) @ pose[:3, :3].T
    o = pose[:3, 3]
    a = d[:, 0] ** 2 + d[:, 1] ** 2
    b = 2 * (o[0] * d[:, 0] + o[1] * d[:, 1])
    c = o[0] ** 2 + o[1] ** 2 - radius(sim.cfg) ** 2
    t = (-b + np.sqrt(b * b - 4 * a * c)) / (2 * a)
    hit = o + t[:, None] * d
    theta = np.arctan2(hit[:, 1], hit[:, 0])
    h, w = texture.shape[:2]
    z0 = 0.2 - 0.5 * sim.cfg.wall_height  # the wall is centred on the shoulder, 0.2 m up
    col = np.clip(((1 - theta / np.pi) * w).astype(int), 0, w - 1)
    row = np.clip(((1 - (hit[:, 2] - z0) / sim.cfg.wall_height) * h).astype(int), 0, h - 1)
    return texture[row, col].reshape(K.height, K.width, 3)


def test_wall_shows_the_panorama_the_right_way_round(sim):
    texture = cv2.cvtColor(cv2.imread(str(sim._texture_path)), cv2.COLOR_BGR2RGB)
    for view in (sim.reference_grid()[31], sim.reference_grid()[58]):
        sim.set_pose(view.pose)
        frame = sim.render()
        assert frame.mask.all()
        grey = cv2.cvtColor(frame.image, cv2.COLOR_RGB2GRAY).astype(float)
        ref = cv2.cvtColor(_expected_view(sim, texture), cv2.COLOR_RGB2GRAY).astype(float)
        diff = np.abs(grey - ref).mean()
        assert diff < 8.0
        assert np.abs(grey[:, ::-1] - ref).mean() > 2.5 * diff  # a mirrored wall would fail
        assert np.abs(grey[::-1] - ref).mean() > 2.5 * diff  # so would an upside-down one


def test_wall_mesh_faces_the_axis():
    lines = wall_obj(0.5, 0.0, 0.4, n_around=4, n_up=1).splitlines()
    vs = np.array([[float(x) for x in ln.split()[1:]] for ln in lines if ln.startswith("v ")])
    for ln in (ln for ln in lines if ln.startswith("f ")):
        a, b, c = (vs[int(p.split("/")[0]) - 1] for p in ln.split()[1:])
        normal = np.cross(b - a, c - a)
        centre = (a + b + c) / 3
        assert normal[:2] @ -centre[:2] > 0  # counter-clockwise seen from the axis


def test_panorama_is_the_same_bytes_from_the_same_seed(tmp_path):
    a = panorama.panorama_file(tmp_path / "a", SMALL_PANORAMA)
    b = panorama.panorama_file(tmp_path / "b", SMALL_PANORAMA)
    assert a.read_bytes() == b.read_bytes()
    other = panorama.build(panorama.PanoramaSpec(width=900, height=200, seed=4))
    image = cv2.cvtColor(cv2.imread(str(a)), cv2.COLOR_BGR2RGB)
    assert image.shape == (200, 900, 3)
    assert not np.array_equal(image, other)


def test_panorama_band_thins_where_features_are_few():
    spec = panorama.PanoramaSpec(width=1350, height=300)
    image = panorama.build(spec)
    grey = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    sift = cv2.SIFT_create(contrastThreshold=0.015)
    xs = np.array([kp.pt[0] for kp in sift.detect(grey, None)]) / spec.width
    thin = np.abs(xs - spec.thin_centre) < spec.thin_width / 2
    full = np.abs(xs - 0.7) < spec.thin_width / 2
    assert thin.sum() < 0.35 * full.sum()
    # sky and ground are smooth: no keypoints high in the sky or low on the ground
    ys = np.array([kp.pt[1] for kp in sift.detect(grey, None)]) / spec.height
    assert np.all((ys > 0.05) & (ys < 0.95))  # the skyline reaches up to 0.07


def test_bad_settings_are_one_line_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="simulator.texture"):
        CylinderSimulator(CylinderConfig(texture=str(tmp_path / "missing.png")), tmp_path)
    with pytest.raises(ConfigError, match="out of the arm's reach"):
        CylinderSimulator(CylinderConfig(distance=0.45, rows=2, columns=2), tmp_path)
    with pytest.raises(ConfigError, match="half circle"):
        CylinderSimulator(CylinderConfig(columns=20), tmp_path)


def test_any_image_is_a_texture(tmp_path):
    path = tmp_path / "stripes.png"
    img = np.zeros((100, 450, 3), np.uint8)
    img[:, :225] = (0, 0, 255)  # BGR: the left half red
    cv2.imwrite(str(path), img)
    s = CylinderSimulator(CylinderConfig(texture=str(path), rows=1, columns=3), tmp_path)
    try:
        s.set_pose(s.reference_grid()[0].pose)  # left: azimuth 100 degrees, red half
        left = s.render().image.reshape(-1, 3).mean(0)
        s.set_pose(s.reference_grid()[2].pose)
        right = s.render().image.reshape(-1, 3).mean(0)
        assert left[0] > 200 and right[0] < 50  # RGB: red on the left only
    finally:
        s.close()


def test_short_cylinder_run_converges(run_task):
    result, out = run_task(
        [
            "+experiment=cylinder_local",
            "simulator.columns=9",
            "simulator.rows=2",
            "task.goal=r0_c06",  # over the motorcycle (the middle, c04, is a night sky)
            "extractor.n_features=300",
            "workers=1",
            "seed=2",
        ]
    )
    assert result["status"] == "converged", result["reason"]
    assert result["final_error"]["translation_rel"] < 0.02
    assert result["final_error"]["rotation_deg"] < 1.0
    # the recording draws the cylinder and the arm
    paths = set(RrdReader(out / "run.rrd").store().schema().entity_paths())
    assert {"/world/scene/semi_cylinder", "/world/robot", "/world/robot/joints"} <= paths


def test_teach_in_interaction_matrix_is_five_dimensional(sim5):
    """Teach-in probes the five motions the arm makes and fits L on the motions produced:
    L is zero on the sixth, and L B has full rank."""
    sim = sim5
    from framework.matching import Matcher, MatcherSettings
    from framework.schema import TeachConfig
    from framework.teach_in import teach_view
    from plugins.extractors.opencv_features import SiftConfig, create_sift

    extractor = create_sift(SiftConfig(n_features=300))
    matcher = Matcher(extractor.norm, sim.intrinsics, MatcherSettings())
    view = teach_view(sim, extractor, matcher, sim.reference_grid()[37], TeachConfig(), 200)
    L = view.interaction
    assert np.all(np.isfinite(L))
    s = np.linalg.svd(L, compute_uv=False)
    assert s[-1] < 1e-9 * s[0]  # zero on the one motion the arm cannot make
    sim.set_pose(view.pose)
    assert np.linalg.matrix_rank(L @ sim.twist_basis()) == 5


@pytest.mark.parametrize(
    ("controller", "level"), [("moments", True), ("moments", False), ("epipolar", False)]
)
def test_one_row_down_converges_with_the_level_arm(run_task, controller, level):
    """One row (5 cm) down: the moments cannot tell a pitch from the vertical shift it
    compensates. Held level, the arm arrives with the moments law; allowed to pitch (all five
    joints), the moments law drifts along that direction and after 150 cycles has not arrived,
    further off than the 2 mm the others reach (4-10 mm, by the CPU's floating point). The
    epipolar controller sees the pitch (E's rotation, the points' rows) and arrives with all
    five joints too."""
    result, _ = run_task(
        [
            "+experiment=cylinder",
            "strategy=fixed",
            f"controller={controller}",
            "simulator.columns=2",
            "simulator.rows=2",
            f"simulator.keep_level={str(level).lower()}",
            "task.start=r0_c00",
            "task.goal=r1_c00",
            "stop.max_iterations=150",
            "recording.enabled=false",
            "workers=1",
        ],
        name=f"level_{controller}_{level}",
    )
    if level or controller == "epipolar":
        assert result["status"] == "converged", result["reason"]
        assert result["final_error"]["translation_m"] < 0.002
        assert result["final_error"]["rotation_deg"] < 1.0
    else:
        assert result["status"] != "converged"
        assert result["final_error"]["translation_m"] > 0.002


@pytest.mark.parametrize("simulator", ["cylinder", "globe_pybullet"])
def test_a_missing_texture_is_one_line_without_pybullets_banner(cli, tmp_path, simulator):
    experiment = "cylinder_local" if simulator == "cylinder" else "sphere_local"
    run = tmp_path / "run"
    proc = cli("run", f"+experiment={experiment}", f"simulator={simulator}",
               "simulator.texture=bluemarble_typo", f"hydra.run.dir={run}")  # fmt: skip
    assert proc.returncode == 2
    assert proc.stdout == ""  # no "pybullet build time" before the error
    (line,) = proc.stderr.splitlines()
    assert line.startswith("error: simulator.texture: no such image file 'bluemarble_typo'")
    assert "allowed:" in line


def test_an_error_after_the_arm_is_built_is_one_line_without_pybullets_banner(cli, tmp_path):
    """A task naming no view of the scene is said once the simulator (PyBullet, whose import
    writes a banner to standard error) is built: still one line, the banner silenced."""
    proc = cli("run", "+experiment=cylinder_local", "task.goal=north_pole",
               "recording.enabled=false", f"hydra.run.dir={tmp_path / 'run'}")  # fmt: skip
    assert proc.returncode == 2
    (line,) = proc.stderr.splitlines()
    assert line.startswith("error: task.goal: 'north_pole' is neither a reference-view id")
