"""The servo loop on rendered globe images: convergence from perturbed starts, the statuses of
the stop rule, and the outputs of a run."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import compose_config
from scipy.spatial.transform import Rotation

from framework.cache import Cache
from framework.criteria import CriteriaSettings
from framework.geometry import make_pose
from framework.loop import Loop, servo_to
from framework.perturbation import Perturbation
from framework.rig import Rig
from framework.runner import RunInfo, Servo
from framework.schema import validate
from framework.strategy import Navigation
from framework.teach_in import teach
from framework.types import Frame
from plugins.strategies.fixed import FixedStrategy

LOCAL = ["+experiment=sphere_local", "recording.enabled=false"]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_converges_from_perturbed_starts_on_rendered_images(run_task, seed):
    result, out = run_task([*LOCAL, f"seed={seed}"])
    assert result["status"] == "converged", result["reason"]
    # started 10% of the camera-to-surface distance and 10 degrees away
    assert result["final_error"]["translation_rel"] < 0.02
    assert result["final_error"]["rotation_deg"] < 1.0
    assert result["iterations"] < 100
    assert result["matches"]["min"] >= 50
    on_disk = json.loads((out / "result.json").read_text())
    assert on_disk["status"] == "converged" and on_disk["view_sequence"] == ["lat+30_lon+015"]
    assert set(on_disk["timing_ms"]) == {"render", "extract", "match", "control", "plan"}
    # how fast it ran: cycles per second of the loop, no faster than its stages allow (their
    # mean per cycle: every cycle's stages run within the loop's clock)
    assert set(on_disk["timing_mean_ms"]) == set(on_disk["timing_ms"])
    stages_ms = sum(on_disk["timing_mean_ms"].values())
    assert 0 < on_disk["loop_hz"] <= 1000.0 / stages_ms
    assert set(on_disk["setup_s"]) == {"teach_in", "training", "graph"}
    assert on_disk["setup_s"]["training"] == on_disk["setup_s"]["graph"] == 0.0  # no graph
    assert 0 <= on_disk["setup_s"]["teach_in"] < on_disk["wall_time_s"]


def test_result_says_whether_the_true_error_is_within_the_tolerances(run_task):
    """Arrival is the controller's own estimate; the paper's law with the diagonal L misjudges
    it (it "converges" 15 cm off): ``within_tolerance`` says so from the true error."""
    result, _ = run_task([*LOCAL, "seed=0"], name="epipolar")
    assert result["status"] == "converged" and result["within_tolerance"] is True
    diagonal = ["controller=moments", "controller.interaction=diagonal"]
    result, _ = run_task([*LOCAL, "seed=0", *diagonal], name="diagonal")
    err = result["final_error"]
    assert result["status"] == "converged" and err["translation_rel"] > 0.05
    assert result["within_tolerance"] is False


@pytest.mark.parametrize("seed", [0, 5])
def test_pybullet_backend_converges_too(run_task, seed):
    result, _ = run_task([*LOCAL, "simulator=globe_pybullet", f"seed={seed}"])
    assert result["status"] == "converged", result["reason"]
    assert result["simulator"] == "globe_pybullet"
    assert result["final_error"]["translation_rel"] < 0.02
    assert result["final_error"]["rotation_deg"] < 1.0


def test_orb_extractor_also_converges(run_task):
    # ORB's binary descriptors have many near ties: the mutual check drops too many matches
    result, _ = run_task([*LOCAL, "extractor=orb", "matcher.mutual=false", "seed=3"])
    assert result["status"] == "converged", result["reason"]
    assert result["final_error"]["translation_rel"] < 0.02
    assert result["final_error"]["rotation_deg"] < 1.0


def test_camera_that_sees_no_feature_is_lost_at_once(cache_dir, tmp_path):
    cfg = validate(compose_config([f"cache_dir={cache_dir}"]))
    with Rig.build(cfg) as rig:
        goal = rig.sim.reference_grid()[30]
        views = teach(rig, [goal], Cache(cache_dir))
        turn = Rotation.from_euler("y", 180, degrees=True).as_matrix()
        looking_away = goal.pose @ make_pose(turn, np.zeros(3))
        servo = Servo(rig.loop, FixedStrategy(), rig.stop)
        nav = Navigation(
            views,
            goal.id,
            servo.start(looking_away),
            lambda features, vid: rig.matcher.match(views[vid].features, features),
            rig.sim.intrinsics,
            CriteriaSettings(),
        )
        result = servo.run(RunInfo(tmp_path, {}, rig.sim, views, looking_away, goal.id), nav)
    assert result["status"] == "lost"
    # recovery looked for any other view first: lost only when none matches
    assert result["reason"] == (
        f"no reference view shares 5 features with the image any more (0 matches with view "
        f"{goal.id}) at iteration 1"
    )
    assert result["recoveries"] == []


class Blackout(Perturbation):
    """A camera whose images at the given cycles are black (a hand over the lens); it notes
    where the camera was at each image."""

    def __init__(self, cycles: set[int], sim):
        self.cycles, self.sim, self.k, self.poses = cycles, sim, 0, []

    def reset(self, seed: int) -> None:
        self.k, self.poses = 0, []

    def apply(self, frame: Frame) -> Frame:
        self.k += 1
        self.poses.append(self.sim.get_pose().copy())
        return Frame(np.zeros_like(frame.image), frame.mask) if self.k in self.cycles else frame


@pytest.mark.parametrize(("coast", "motion"), [(3, "last"), (3, "hold"), (0, "last")])
def test_two_black_frames_are_coasted_through(cache_dir, coast, motion):
    cfg = validate(compose_config([f"cache_dir={cache_dir}"]))
    with Rig.build(cfg) as rig:
        goal = rig.sim.reference_grid()[30]
        views = teach(rig, [goal], Cache(cache_dir))
        wd = rig.sim.working_distance
        turn = Rotation.from_euler("xyz", [4, -3, 5], degrees=True).as_matrix()
        rig.sim.set_pose(goal.pose @ make_pose(turn, np.array([0.08, -0.05, 0.04]) * wd))
        blackout = Blackout({3, 4}, rig.sim)
        loop = Loop(
            rig.sim, rig.extractor, rig.matcher, rig.controller, rig.max_points,
            perturbation=blackout, coast=coast, coast_motion=motion,
        )  # fmt: skip
        arrival = servo_to(loop, views[goal.id], rig.stop, 100, seed=0)
    assert arrival.matches[2] == 0  # nothing to see in cycle 3 (nor in 4)
    if coast:  # two cycles coasted through, then servoing on as before
        assert arrival.status == "converged" and arrival.matches[3] == 0
        assert arrival.phases[2:4] == ["coast", "coast"] and "coast" not in arrival.phases[4:]
        # the last twist carries the camera on; holding, it stands where it lost the view
        p = blackout.poses  # p[k]: where image k + 1 was taken
        moved = [not np.allclose(p[2], p[3]), not np.allclose(p[3], p[4])]
        assert moved == ([True, True] if motion == "last" else [False, False])
    else:  # the paper's rule: lost at the first frame without features
        assert (arrival.status, arrival.iterations) == ("lost", 3)


def test_start_on_the_far_side_fails_and_says_where(run_task):
    result, out = run_task([*LOCAL, "task.start=lat-30_lon-165"])
    # a few chance matches survive the ratio test; the run must still end, not converge
    assert result["status"] in ("lost", "diverged")
    assert "lat+30_lon+015" in result["reason"]
    assert json.loads((out / "result.json").read_text())["status"] == result["status"]


def test_iteration_budget_gives_timeout(run_task):
    result, _ = run_task([*LOCAL, "stop.max_iterations=3"])
    assert result["status"] == "timeout"
    assert result["iterations"] == 3
    assert result["final_error"]["translation_m"] > 0.01


def test_views_json_lists_the_taught_views(run_task):
    _, out = run_task(LOCAL)
    views = json.loads((out / "views.json").read_text())["views"]
    assert [v["id"] for v in views] == ["lat+30_lon+015"]
    assert views[0]["features"] > 100 and len(views[0]["pose"]) == 4


def test_cli_run_writes_result_and_recording(cli, tmp_path, cache_dir):
    run_dir = tmp_path / "cli"
    proc = cli(
        "run", "+experiment=sphere_local", f"cache_dir={cache_dir}", f"hydra.run.dir={run_dir}"
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1].startswith("converged:")
    result = json.loads((run_dir / "result.json").read_text())
    assert result["status"] == "converged"
    assert result["overrides"][0] == "+experiment=sphere_local"
    assert (run_dir / "run.rrd").stat().st_size > 10_000


def test_cli_multirun_lands_each_job_in_its_own_directory(cli, tmp_path, cache_dir):
    sweep = tmp_path / "sweep"
    proc = cli(
        "run",
        "-m",
        "+experiment=sphere_local",
        "seed=4,5",
        "recording.enabled=false",
        f"cache_dir={cache_dir}",
        f"hydra.sweep.dir={sweep}",
    )
    assert proc.returncode == 0, proc.stderr
    statuses = [json.loads((sweep / j / "result.json").read_text())["status"] for j in "01"]
    assert statuses == ["converged", "converged"]


def test_divergence_needs_a_growth_that_lasts():
    from framework.stop import growth as _growth

    # new features enter the set: the first estimates jump, then the offset falls
    transient = [0.2, 0.25, 0.3, 1.4, 1.2, 0.9, 0.8, 0.6, 0.5, 0.4, 0.3]
    assert _growth(transient, 5) < 4.0
    # the camera runs away: the offset keeps growing
    runaway = [0.2, 0.22, 0.25, 0.3, 0.3, 0.6, 1.5, 1.8, 2.2, 2.6, 3.0]
    assert _growth(runaway, 5) > 4.0
    assert _growth(runaway[:9], 5) == 0.0  # too early to tell
