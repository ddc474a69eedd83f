"""The controllers: the epipolar geometry and the points' interaction matrix on constructed
scenes; on rendered images convergence from constructed starts, the latched hand-over, the
arm's subspace; a controller written outside the tree, selected through ``plugins=[...]``."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, compose_config
from scipy.spatial.transform import Rotation

from framework.cache import Cache
from framework.controller import Command, CommandError, checked_command
from framework.geometry import make_pose, pose_error, twist_to_transform
from framework.loop import servo_to
from framework.registry import load_registry
from framework.rig import Rig
from framework.schema import validate
from framework.teach_in import teach
from plugins.controllers.epipolar import point_interaction, pose_rotation, relative_rotation


def points_in_front(rng: np.random.Generator, n: int = 80) -> np.ndarray:
    """Points (n, 3) in the reference camera's frame, 1.5-2.5 deep, in a 50 degree cone."""
    z = rng.uniform(1.5, 2.5, n)
    xy = rng.uniform(-0.45, 0.45, (n, 2)) * z[:, None]
    return np.column_stack((xy, z))


def seen_from(pose: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Normalised image positions of reference-frame ``points`` seen by a camera at ``pose``
    (in the reference camera's frame)."""
    local = (np.linalg.inv(pose) @ np.column_stack((points, np.ones(len(points)))).T).T[:, :3]
    return local[:, :2] / local[:, 2:3]


def test_points_interaction_matrix_predicts_the_image_motion():
    rng = np.random.default_rng(0)
    P = points_in_front(rng)
    s0 = seen_from(np.eye(4), P)
    L = point_interaction(s0, P[:, 2])
    for axis in range(6):
        twist = np.zeros(6)
        twist[axis] = 1e-6
        ds = (seen_from(twist_to_transform(twist), P) - s0).ravel()
        np.testing.assert_allclose(ds, L @ twist, atol=1e-10)


@pytest.mark.parametrize("angle_deg", [5.0, 20.0, 60.0])
def test_essential_matrix_gives_the_rotation_that_aligns_the_camera(angle_deg):
    rng = np.random.default_rng(int(angle_deg))
    P = points_in_front(rng)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    R = Rotation.from_rotvec(np.radians(angle_deg) * axis).as_matrix()
    current = make_pose(R, np.array([0.3, -0.1, 0.2]))
    epi = relative_rotation(seen_from(np.eye(4), P), seen_from(current, P), 1e-4, 20)
    assert epi is not None and epi.inliers >= 70
    # turning the current camera by the rotation faces it as the reference camera
    turned = R @ Rotation.from_rotvec(epi.rotvec).as_matrix()
    assert np.degrees(Rotation.from_matrix(turned).magnitude()) < 0.01
    assert epi.parallax > 0.05  # a real baseline: the derotated points still move


def test_essential_matrix_is_not_trusted_on_too_few_points():
    rng = np.random.default_rng(1)
    P = points_in_front(rng, 12)
    current = make_pose(np.eye(3), np.array([0.2, 0.0, 0.0]))
    assert relative_rotation(seen_from(np.eye(4), P), seen_from(current, P), 1e-4, 20) is None


def test_essential_matrix_of_mostly_wrong_matches_is_not_trusted():
    rng = np.random.default_rng(2)
    P = points_in_front(rng, 40)
    current = make_pose(np.eye(3), np.array([0.2, 0.0, 0.0]))
    seen = seen_from(current, P)
    seen[8:] = rng.uniform(-0.4, 0.4, (32, 2))  # 32 of 40 matches wrong
    assert relative_rotation(seen_from(np.eye(4), P), seen, 1e-4, 20) is None


def test_a_pure_rotation_makes_the_essential_matrix_degenerate():
    """No baseline: every point fits some E, but no pose puts them in front of both cameras
    with a translation; the controller then hands over to the points law."""
    rng = np.random.default_rng(3)
    P = points_in_front(rng)
    turn = Rotation.from_rotvec(np.radians([0.4, -0.3, 0.2])).as_matrix()
    noisy = seen_from(make_pose(turn, np.zeros(3)), P) + rng.normal(0, 3e-4, (80, 2))
    epi = relative_rotation(seen_from(np.eye(4), P), noisy, 1e-3, 20)
    assert epi is not None and epi.degenerate


def test_pnp_on_the_depths_gives_the_rotation_from_few_points():
    """Eight keypoints at their depths give the current camera's pose (PnP): the same
    rotation to make as from E, where E has too few points to be trusted."""
    rng = np.random.default_rng(4)
    P = points_in_front(rng, 8)
    R = Rotation.from_rotvec(np.radians(40.0) * np.array([0.6, 0.0, 0.8])).as_matrix()
    current = make_pose(R, np.array([0.4, -0.2, 0.1]))
    ref, cur = seen_from(np.eye(4), P), seen_from(current, P)
    assert relative_rotation(ref, cur, 1e-4, 12) is None
    rotvec, t = pose_rotation(ref, cur, P[:, 2], 1e-3, 6)
    turned = R @ Rotation.from_rotvec(rotvec).as_matrix()
    assert np.degrees(Rotation.from_matrix(turned).magnitude()) < 0.01
    # t: the reference camera's origin in the current camera's frame
    np.testing.assert_allclose(t, (np.linalg.inv(current) @ [0, 0, 0, 1])[:3], atol=1e-6)


def test_pnp_is_not_trusted_on_too_few_or_mostly_wrong_points():
    rng = np.random.default_rng(5)
    P = points_in_front(rng, 10)
    current = make_pose(np.eye(3), np.array([0.3, 0.0, 0.0]))
    ref, cur = seen_from(np.eye(4), P), seen_from(current, P)
    assert pose_rotation(ref[:5], cur[:5], P[:5, 2], 1e-3, 6) is None
    cur[3:] = rng.uniform(-0.4, 0.4, (7, 2))  # 7 of 10 matches wrong
    assert pose_rotation(ref, cur, P[:, 2], 1e-3, 6) is None


def test_e_is_trusted_only_while_its_roll_agrees_with_the_keypoints():
    """The rotation vector's optical-axis part is the roll to make; f_gamma (eq. 1), the mean
    change of the SIFT orientations, measures the same roll (both -theta for a camera rolled
    by theta, measured on the globe). A far-off E is caught by it, across the +-pi wrap too."""
    from framework.types import Intrinsics
    from plugins.controllers.epipolar import EpipolarConfig, EpipolarController, Epipole

    c = EpipolarController(EpipolarConfig(), 1.0, Intrinsics.from_fov(320, 240, 55.0))
    error = np.zeros(6)
    error[5] = np.radians(-100.0)
    assert c.agrees(Epipole(np.radians([1.0, 2.0, -95.0]), 0.1, 30), error)
    assert not c.agrees(Epipole(np.radians([1.0, 2.0, -10.0]), 0.1, 30), error)
    error[5] = np.radians(179.0)
    assert c.agrees(Epipole(np.radians([0.0, 0.0, -175.0]), 0.1, 30), error)


def test_the_loop_resets_the_controller_when_the_target_changes(cache_dir):
    import controller_for_tests as flat

    with rig_for([], cache_dir) as rig:
        grid = {g.id: g for g in rig.sim.reference_grid()}
        views = teach(rig, [grid["lat+30_lon+015"], grid["lat+30_lon+000"]], Cache(cache_dir))
        rig.loop.controller = flat.FlatIBVS(flat.FlatConfig(), rig.sim.working_distance)
        rig.sim.set_pose(views["lat+30_lon+015"].pose)
        flat.CALLS.clear()
        rig.loop.begin()
        for vid in ("lat+30_lon+015", "lat+30_lon+015", "lat+30_lon+000"):
            rig.loop.observe(views[vid])
        rig.loop.begin()  # a transition from a restored state, to the same view
        rig.loop.observe(views["lat+30_lon+000"])
    assert flat.CALLS == ["reset", "command", "command", "reset", "command", "reset", "command"]


def rig_for(overrides: list[str], cache_dir: Path) -> Rig:
    return Rig.build(validate(compose_config([f"cache_dir={cache_dir}", *overrides])))


def servo(rig: Rig, view, start: np.ndarray, budget: int):
    """Servo from ``start`` with the rig's loop and stop rule: (status, iterations, phases)."""
    rig.sim.set_pose(start)
    arrival = servo_to(rig.loop, view, rig.stop, budget)
    return arrival.status, arrival.iterations, arrival.phases


def test_epipolar_hands_over_once_and_arrives_from_the_neighbouring_view(cache_dir):
    """One grid step (15 degrees) over Africa: E's rotation far, point IBVS near, the hand-over
    latched (no far cycle after the first near one), and the arrival within the tolerance."""
    with rig_for(["controller=epipolar"], cache_dir) as rig:
        grid = {g.id: g for g in rig.sim.reference_grid()}
        views = teach(rig, [grid["lat+30_lon+015"]], Cache(cache_dir))
        view = views["lat+30_lon+015"]
        status, iterations, phases = servo(rig, view, grid["lat+30_lon+000"].pose, 80)
        assert status == "converged", phases
        assert phases[0] == "far" and "near" in phases
        first_near = phases.index("near")
        assert "far" not in phases[first_near:]
        translation, rotation = pose_error(rig.sim.get_pose(), view.pose)
        assert translation / rig.sim.working_distance < 0.005
        assert rotation < 0.3


@pytest.mark.parametrize(
    ("start", "goal"),
    [
        # from the north pole to a view across the pole's meridian: a half turn of roll, whose
        # SIFT orientation changes straddle +-pi (f_gamma must say a half turn, not zero)
        ("north_pole", "lat+60_lon-180"),
        # 51 degrees round the pole and 120 of roll: 23 shared features, whose first E is
        # degenerate from chance inliers far from the view (no hand-over there)
        ("lat+60_lon-180", "lat+60_lon+060"),
    ],
)
def test_epipolar_arrives_across_the_pole(cache_dir, start, goal):
    with rig_for(["controller=epipolar", "extractor.n_features=300"], cache_dir) as rig:
        grid = {g.id: g for g in rig.sim.reference_grid()}
        poses = {**{k: g.pose for k, g in grid.items()}, **rig.sim.named_poses()}
        view = teach(rig, [grid[goal]], Cache(cache_dir))[goal]
        status, iterations, phases = servo(rig, view, poses[start], 120)
        assert status == "converged", (status, iterations, phases)
        assert "far" in phases  # E trusted on the way
        translation, rotation = pose_error(rig.sim.get_pose(), view.pose)
        assert translation / rig.sim.working_distance < 0.01 and rotation < 0.5


def test_epipolar_with_few_matches_takes_the_rotation_from_pnp(cache_dir):
    """Two grid steps to the south pole with 10 shared features, too few for E: the rotation
    from PnP on the taught depths brings the camera there (far phase first, point IBVS last);
    without it (``pnp_min_inliers=0``) point IBVS works this far from the view from the first
    cycle, which turns the camera away: it loses the features, or arrives later (how far the
    features hold out differs with the CPU's SIMD path)."""
    runs = {}
    for pnp in (6, 0):
        overrides = [
            "controller=epipolar",
            "extractor.n_features=300",
            f"controller.pnp_min_inliers={pnp}",
            "stop.coast=0",
            "simulator.lat_step_deg=30",
            "simulator.lon_step_deg=30",
        ]
        with rig_for(overrides, cache_dir) as rig:
            grid = {g.id: g for g in rig.sim.reference_grid()}
            view = teach(rig, [grid["south_pole"]], Cache(cache_dir))["south_pole"]
            runs[pnp] = servo(rig, view, grid["lat-30_lon+090"].pose, 80)
            if pnp:
                translation, rotation = pose_error(rig.sim.get_pose(), view.pose)
    status, iterations, phases = runs[6]
    assert status == "converged", (status, iterations, phases)
    assert phases[0] == "far" and phases[-1] == "near"
    assert translation / rig.sim.working_distance < 0.005 and rotation < 0.3
    status, late, phases = runs[0]
    assert phases[0] == "points"
    assert status != "converged" or late > iterations, (status, late, iterations)


@pytest.mark.parametrize("controller", ["moments", "epipolar"])
def test_each_controller_converges_from_constructed_starts(cache_dir, controller):
    """Starts 15% of the working distance and 10 degrees off the view, about three axes."""
    with rig_for([f"controller={controller}"], cache_dir) as rig:
        gv = next(g for g in rig.sim.reference_grid() if g.id == "lat+30_lon+015")
        view = teach(rig, [gv], Cache(cache_dir))[gv.id]
        wd = rig.sim.working_distance
        for k, axis in enumerate(np.eye(3)):
            turn = Rotation.from_rotvec(np.radians(10.0) * axis).as_matrix()
            shift = 0.15 * wd * np.roll([1.0, 0.0, 0.0], k + 1)
            status, iterations, _ = servo(rig, view, view.pose @ make_pose(turn, shift), 150)
            assert status == "converged", (controller, k)
            translation, rotation = pose_error(rig.sim.get_pose(), view.pose)
            assert translation / wd < 0.01 and rotation < 0.5, (controller, k)


def test_epipolar_on_the_arm_arrives_in_the_arms_motions(cache_dir):
    """One column over on the semi-cylinder, the level arm (four motions): the far phase's
    six rows (three moments, three rotations) are solved in the arm's motions, and the
    camera arrives to a millimetre."""
    small = ["simulator=cylinder", "simulator.columns=2", "simulator.rows=2"]
    with rig_for([*small, "controller=epipolar"], cache_dir) as rig:
        grid = {g.id: g for g in rig.sim.reference_grid()}
        view = teach(rig, [grid["r0_c01"]], Cache(cache_dir))["r0_c01"]
        status, _, phases = servo(rig, view, grid["r0_c00"].pose, 120)
        assert status == "converged", phases
        assert "far" in phases and phases[-1] == "near"
        translation, rotation = pose_error(rig.sim.get_pose(), view.pose)
        assert translation < 0.003 and rotation < 0.5


def test_controllers_are_listed_as_plugins(cli):
    proc = cli("plugins")
    assert proc.returncode == 0, proc.stderr
    rows = [line for line in proc.stdout.splitlines() if "controller" in line]
    assert any("moments" in r for r in rows) and any("epipolar" in r for r in rows)
    assert set(load_registry().names("controller")) >= {"moments", "epipolar"}


def test_a_controller_written_outside_the_tree_runs_through_plugins(cli, tmp_path, cache_dir):
    run_dir = tmp_path / "flat"
    proc = cli(
        "run",
        "+experiment=sphere_local",
        f"hydra.searchpath=[file://{ROOT / 'tests' / 'conf'}]",
        "plugins=[controller_for_tests]",
        "controller=flat_ibvs",
        f"cache_dir={cache_dir}",
        f"hydra.run.dir={run_dir}",
        "recording.enabled=false",
        env={"PYTHONPATH": str(ROOT / "tests")},
    )
    assert proc.returncode == 0, proc.stderr
    result = json.loads((run_dir / "result.json").read_text())
    assert result["controller"] == "flat_ibvs"
    assert result["status"] == "converged", result["reason"]
    assert result["phases"] == {"flat": result["iterations"]}


def test_everything_learned_is_keyed_by_the_controller(cache_dir):
    """Training runs (hence networks, edge costs, the oracle's transitions) belong to one
    controller; the taught views (images, L, depths) are shared by all."""
    from framework.dataset import TrainingDesign, dataset_key

    keys, views = {}, {}
    for controller in ("controller=moments", "controller=epipolar", "controller.gain=0.4"):
        with rig_for([controller], cache_dir) as rig:
            keys[controller] = dataset_key(rig, {"a": Path("a.npz")}, TrainingDesign())
            views[controller] = json.dumps(rig.view_key(), sort_keys=True, default=str)
    assert len(set(keys.values())) == 3
    assert len(set(views.values())) == 1


def test_an_edited_controller_learns_anew(cache_dir, tmp_path):
    """The controller's code is in the key of what it learns: the same module the same key,
    an edited one (a comment suffices) a new one, so no training run of the old law is
    reused."""
    import importlib.util

    from framework.rig import source_digest
    from plugins.controllers import epipolar

    def digest_of(text: str, name: str):
        path = tmp_path / f"{name}.py"
        path.write_text(text)
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return source_digest(module.create)

    law = "def create(cfg, **_):\n    return None\n"
    assert digest_of(law, "law_a") == digest_of(law, "law_b")
    assert digest_of(law + "# tuned\n", "law_c") != digest_of(law, "law_a")
    with rig_for(["controller=epipolar"], cache_dir) as rig:
        assert rig.controller_key()["code"] == source_digest(epipolar.create)


def test_epipolar_survives_the_image_of_its_own_view():
    """At the reference pose itself (a random pair starts there) the matched points do not
    move: OpenCV's five-point solver asserts on that sample. No trusted E: the near law."""
    from plugins.controllers.epipolar import relative_rotation

    points = np.random.default_rng(0).uniform(-0.3, 0.3, (40, 2))
    assert relative_rotation(points, points.copy(), 1e-3, 12) is None


@pytest.mark.parametrize(
    ("command", "message"),
    [
        ("twist", "str; allowed: a Command"),
        (Command(np.zeros(3), np.zeros(6)), "a twist of shape (3,); allowed: 6 finite numbers"),
        (Command(np.full(6, np.nan), np.zeros(6)), "a twist of shape (6,) with NaN or inf;"),
        (Command(np.zeros(6), np.array([0, 0, np.inf, 0, 0, 0])), "an offset of shape (6,) with"),
    ],
)
def test_a_command_the_loop_cannot_apply_names_the_controller(command, message):
    """A twist of the wrong shape failed inside scipy's rotations, a NaN one inside an SVD;
    both are the controller's bug, said as such before the camera moves."""

    class Broken:
        pass

    with pytest.raises(CommandError, match=r"^controller Broken returned .*" + re.escape(message)):
        checked_command(command, Broken())
    fine = Command(np.zeros(6), np.ones(6))
    assert checked_command(fine, Broken()) is fine
