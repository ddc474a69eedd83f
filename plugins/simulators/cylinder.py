"""``cylinder``: the paper's robot experiment (section IV-B): the inner surface of a
semi-cylinder seen by a camera on a 5-DOF Katana-like arm, in PyBullet.

Scene. The semi-cylinder has its axis on the world z axis and spans azimuths 0..180 degrees
(the y >= 0 half); its arc is ``arc_length`` (1.8 m: radius 1.8 / pi = 0.573 m) and its wall
``wall_height`` (0.4 m) high, centred on the arm's shoulder height. The wall is a triangle mesh
(Wavefront OBJ, generated once and cached) facing the axis, textured with a panorama
(:mod:`plugins.simulators.panorama`, or any image given as ``texture``) so that, seen from
inside, the panorama reads left to right the right way round: its left edge is at azimuth 180
degrees, its right edge at 0, its top row at the top of the wall. PyBullet renders headless
with TinyRenderer, pure ambient light, as ``globe_pybullet`` does.

Robot. ``katana.urdf``: base yaw, shoulder, elbow, wrist pitch, wrist roll (the Katana 6M's
proportions and joint spans), the base on the cylinder axis, the camera on the gripper looking
along the tool axis. The camera is wherever the arm's forward kinematics put it
(``p.getLinkState``), so it always sees what the arm really does:

* :meth:`set_pose` solves inverse kinematics for the reachable configuration nearest the pose
  (damped Gauss-Newton on PyBullet's Jacobian from an analytic seed, joint limits kept; the
  distance weighs translation in working distances against rotation in radians);
* :meth:`apply_twist` maps the camera twist to joint velocities by damped least squares on the
  camera-frame Jacobian (``p.calculateJacobian``), in ``substeps`` steps within the control
  period, clamping a joint at its limit and redistributing the motion to the others;
* :meth:`twist_basis` is that Jacobian: the five camera twists the joints produce. With three
  parallel pitch axes the arm cannot translate sideways and yaw about the vertical
  independently (the base yaw couples them), so the controller and teach-in work in these five
  directions (:func:`framework.controller.solve_in_subspace`), as the paper's 5-DOF control
  does.
  With ``keep_level`` (the default) the optical axis stays level, as at every reference view:
  the sum of the three pitch joints, the axis' elevation, is held, and the control runs in the
  remaining four directions. The moments of eq. 1-3 barely see a pitch combined with the
  vertical shift that keeps the image centre on the same wall point (a rotation about that
  point): with a 60 degree field of view its only trace is the perspective distortion in
  f_alpha, about 1% of the shift's effect, below the noise of a changing matched set. Allowed
  to pitch, the controller drifts along that direction (to 30-45 degrees) and loses the wall
  even one row (5 cm) away; held level, the same transitions converge to below a millimetre.

Reference views: a ``rows`` x ``columns`` grid (15 x 6 in the paper), ``col_step_deg`` (10)
apart around the axis and ``row_step`` (5 cm) apart vertically, centred on the wall, each
looking square at the wall from ``distance`` in front of it with image up along the axis. Ids
are ``r<row>_c<column>`` with the column zero-padded to two digits, row 0 at the top and column
0 on the left as the camera sees the wall: ``r0_c00`` is the upper-left view, ``r5_c14`` the
lower-right one (named poses ``upper_left`` and ``lower_right``).
"""

from __future__ import annotations

import hashlib
import importlib.resources
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from framework import hookimpl
from framework.cache import Cache, digest, read_image, write_image
from framework.errors import ConfigError, check_range
from framework.geometry import look_at, make_pose
from framework.simulator import MAX_IMAGE, Simulator
from framework.types import Frame, GridView, Intrinsics
from plugins.simulators import panorama
from plugins.simulators.bullet import pybullet
from plugins.simulators.tiny_renderer import projection_matrix, render_unlit

#: The arm's moving joints, base to wrist, and the links drawn as its kinematic chain.
JOINTS = ("base_yaw", "shoulder", "elbow", "wrist_pitch", "wrist_roll")
CHAIN = ("base_link", "column", "upper_arm", "forearm", "wrist", "gripper", "camera", "tcp")
CAMERA_LINK = "camera"

#: Wall segments around the half circle and up the wall.
N_AROUND = 180
N_UP = 4

#: Largest texture coordinate written (TinyRenderer wraps 1.0 to 0.0; see globe_pybullet).
_UV_MAX = 1.0 - 1e-6

#: IK: a grid view must be reached to within this (translation / working distance and radians).
REACH_TOLERANCE = 1e-5


@dataclass
class CylinderConfig:
    """Settings of the semi-cylinder scene (section IV-B)."""

    #: Any panorama image (left to right across the half circle, top row at the top of the
    #: wall); empty: the panorama built from scikit-image's photographs (``panorama_seed``).
    texture: str = ""
    panorama_seed: int = 0
    #: Width in pixels of the built panorama (its height follows the wall's aspect ratio).
    texture_width: int = 2700
    #: Length of the half circle's arc and height of the wall, metres.
    arc_length: float = 1.8
    wall_height: float = 0.4
    #: Camera-to-wall distance at the reference views, metres.
    distance: float = 0.2
    width: int = 320
    height: int = 240
    hfov_deg: float = 60.0
    columns: int = 15
    rows: int = 6
    col_step_deg: float = 10.0
    row_step: float = 0.05
    #: Damped least squares: damping (in the scaled units of the Jacobian) and the number of
    #: integration steps within one control period.
    damping: float = 0.01
    substeps: int = 4
    #: Keep the optical axis level (the three pitch joints' sum fixed), as at every reference
    #: view: the control then runs in the 4 camera motions that keep it level. The moments
    #: cannot tell the fifth, a pitch with the matching vertical shift, from standing still
    #: (measured at r1_c00: 4.3 cm and 11.5 degrees off left |f(I)| < 0.004), so a controller
    #: allowed to pitch drifts along it and loses the wall; false: all five joints.
    keep_level: bool = True

    def check(self) -> None:
        validate(self)


def urdf_path() -> Path:
    """The arm's URDF, shipped with the package."""
    return Path(str(importlib.resources.files("plugins.simulators") / "katana.urdf"))


def radius(cfg: CylinderConfig) -> float:
    return cfg.arc_length / np.pi


def wall_obj(r: float, z0: float, z1: float, n_around: int = N_AROUND, n_up: int = N_UP) -> str:
    """The semi-cylinder's inner wall as Wavefront OBJ text (texture coordinates, normals).

    Azimuth 0..180 degrees, z0..z1. Texture u runs from 0 at azimuth 180 to 1 at azimuth 0 (so
    the texture reads left to right seen from the axis), v from 0 at the bottom to 1 at the top
    (OBJ convention; PyBullet flips rows on upload). Normals point at the axis and triangles
    are counter-clockwise seen from inside.
    """
    lines = [f"# semi-cylinder inner wall r={r:.6f} z={z0:.6f}..{z1:.6f}, generated by cylinder"]
    index = {}
    for i in range(n_up + 1):
        t = i / n_up
        z = z0 + (z1 - z0) * t
        for j in range(n_around + 1):
            u = j / n_around
            theta = np.pi * (1.0 - u)
            c, s = np.cos(theta), np.sin(theta)
            lines.append(f"v {r * c:.7f} {r * s:.7f} {z:.7f}")
            lines.append(f"vt {min(u, _UV_MAX):.7f} {min(t, _UV_MAX):.7f}")
            lines.append(f"vn {-c:.7f} {-s:.7f} 0.0000000")
            index[i, j] = len(index) + 1

    def face(*vs: tuple[int, int]) -> str:
        return "f " + " ".join(f"{index[v]}/{index[v]}/{index[v]}" for v in vs)

    # Seen from the axis, +u (increasing j) is to the right and +i is up: counter-clockwise
    # is (i, j) -> (i, j + 1) -> (i + 1, j + 1).
    for i in range(n_up):
        for j in range(n_around):
            lines.append(face((i, j), (i, j + 1), (i + 1, j + 1)))
            lines.append(face((i, j), (i + 1, j + 1), (i + 1, j)))
    return "\n".join(lines) + "\n"


def mesh_file(cache_dir: Path, r: float, z0: float, z1: float) -> Path:
    """The cached wall OBJ (written on first use)."""
    key = digest("semi_cylinder", 1, round(r, 9), round(z0, 9), round(z1, 9), N_AROUND, N_UP)
    return Cache(cache_dir).get_or_build(
        "meshes",
        f"semi_cylinder_{key}",
        ".obj",
        lambda tmp: tmp.write_text(wall_obj(r, z0, z1)),
        lambda path: path,
    )


def texture_file(cfg: CylinderConfig, cache_dir: Path) -> Path:
    """The panorama image the wall carries: ``cfg.texture`` or the built one."""
    if cfg.texture:
        src = Path(cfg.texture).expanduser()
        if src.is_dir():
            raise ConfigError(f"simulator.texture: '{src}' is a directory; allowed: an image file")
        if not src.is_file():
            raise ConfigError(
                f"simulator.texture: no such image file '{src}'; allowed: an image file, or "
                "empty for the panorama built from scikit-image's photographs"
            )
        image = cv2.imread(str(src), cv2.IMREAD_COLOR)
        if image is None:
            raise ConfigError(f"simulator.texture: '{src}' is not an image OpenCV can read")
        # PyBullet reads PNG/JPEG itself; re-encode anything else into the cache as PNG.
        if src.suffix.lower() in (".png", ".jpg", ".jpeg"):
            return src
        return Cache(cache_dir).get_or_build(
            "textures",
            f"cylinder-{digest(str(src.resolve()), src.stat().st_size, src.stat().st_mtime_ns)}",
            ".png",
            lambda tmp: write_image(tmp, image),
            read_image,
        )
    height = max(16, round(cfg.texture_width * cfg.wall_height / cfg.arc_length))
    spec = panorama.PanoramaSpec(width=cfg.texture_width, height=height, seed=cfg.panorama_seed)
    return panorama.panorama_file(cache_dir, spec)


def validate(cfg: CylinderConfig) -> None:
    """Every setting in range, one :class:`ConfigError` line otherwise (the registry calls this
    through :meth:`CylinderConfig.check` before anything is built)."""
    for key in ("arc_length", "wall_height"):
        check_range(f"simulator.{key}", getattr(cfg, key), 0.0, 100.0, low_open=True)
    check_range("simulator.width", cfg.width, 16, MAX_IMAGE)
    check_range("simulator.height", cfg.height, 16, MAX_IMAGE)
    check_range("simulator.texture_width", cfg.texture_width, 64, 16384)
    check_range("simulator.hfov_deg", cfg.hfov_deg, 1.0, 170.0, low_open=True, high_open=True)
    check_range("simulator.damping", cfg.damping, 0.0, None, low_open=True)
    # a step of 0 puts every column (row) of the grid at one pose: duplicate views
    check_range("simulator.col_step_deg", cfg.col_step_deg, 0.0, 180.0, low_open=True)
    check_range("simulator.row_step", cfg.row_step, 0.0, None, low_open=True)
    check_range("simulator.panorama_seed", cfg.panorama_seed, 0, None)
    check_range("simulator.distance", cfg.distance, 0.0, None, low_open=True)
    if not 0 < cfg.distance < radius(cfg):
        raise ConfigError(
            f"simulator.distance must be in (0, {radius(cfg):.3f}) m (the cylinder's radius),"
            f" got {cfg.distance}"
        )
    if cfg.width < 16 or cfg.height < 16:
        raise ConfigError("simulator.width and simulator.height must be at least 16 pixels")
    if not 1.0 < cfg.hfov_deg < 170.0:
        raise ConfigError(f"simulator.hfov_deg must be in (1, 170), got {cfg.hfov_deg}")
    if cfg.columns < 1 or cfg.rows < 1:
        raise ConfigError("simulator.columns and simulator.rows must be at least 1")
    if (cfg.columns - 1) * cfg.col_step_deg >= 180.0 or cfg.col_step_deg < 0:
        raise ConfigError(
            "simulator.columns x col_step_deg must fit in the half circle:"
            f" (columns - 1) * col_step_deg < 180, got {(cfg.columns - 1) * cfg.col_step_deg}"
        )
    if (cfg.rows - 1) * cfg.row_step >= cfg.wall_height or cfg.row_step < 0:
        raise ConfigError(
            "simulator.rows x row_step must fit on the wall: (rows - 1) * row_step <"
            f" wall_height = {cfg.wall_height}"
        )
    if cfg.damping <= 0 or cfg.substeps < 1:
        raise ConfigError("simulator.damping must be > 0 and simulator.substeps >= 1")
    if cfg.texture_width < 64:
        raise ConfigError("simulator.texture_width must be at least 64 pixels")


def level(pose: np.ndarray) -> np.ndarray:
    """``pose`` turned by the smallest rotation that makes its optical axis horizontal."""
    z = pose[:3, 2]
    horizontal = np.array([z[0], z[1], 0.0])
    if np.linalg.norm(horizontal) < 1e-9:
        raise ValueError("a camera looking straight up or down has no level pose")
    horizontal /= np.linalg.norm(horizontal)
    axis = np.cross(z, horizontal)
    angle = np.arctan2(np.linalg.norm(axis), z @ horizontal)
    turn = Rotation.from_rotvec(axis / max(np.linalg.norm(axis), 1e-300) * angle).as_matrix()
    return make_pose(turn @ pose[:3, :3], pose[:3, 3])


def view_id(row: int, col: int) -> str:
    return f"r{row}_c{col:02d}"


class CylinderSimulator(Simulator):
    """A camera on a 5-DOF arm inside a textured semi-cylinder (PyBullet, TinyRenderer)."""

    def __init__(self, cfg: CylinderConfig, cache_dir: Path):
        validate(cfg)
        self.cfg = cfg
        self._intrinsics = Intrinsics.from_fov(cfg.width, cfg.height, cfg.hfov_deg)
        self._projection = projection_matrix(self._intrinsics, 0.01, 5.0)
        self._wd = float(cfg.distance)
        self._level_projection, self._level_basis = self._level_motions()
        texture = texture_file(cfg, Path(cache_dir))  # a bad one is said before the banner
        self._p = pybullet()  # imported here, quietly (plugins.simulators.bullet)
        self._client = self._p.connect(self._p.DIRECT)
        if self._client < 0:
            raise RuntimeError("cylinder: could not connect to PyBullet (DIRECT)")
        try:
            self._load_arm()
            z_mid = self._shoulder_height
            self._z0, self._z1 = z_mid - 0.5 * cfg.wall_height, z_mid + 0.5 * cfg.wall_height
            self._load_wall(Path(cache_dir), texture)
            self._texture_path = texture
            self._grid = self._make_grid()
        except Exception:
            self.close()
            raise

    # -- construction ------------------------------------------------------------------------

    def _load_arm(self) -> None:
        p, cid = self._p, self._client
        self._robot = p.loadURDF(str(urdf_path()), useFixedBase=True, physicsClientId=cid)
        names = {}
        for j in range(p.getNumJoints(self._robot, physicsClientId=cid)):
            info = p.getJointInfo(self._robot, j, physicsClientId=cid)
            names[info[1].decode()] = (j, info)
        self._links = {"base_link": -1}
        for _name, (j, info) in names.items():
            self._links[info[12].decode()] = j
        self._joints = [names[n][0] for n in JOINTS]
        self._lower = np.array([names[n][1][8] for n in JOINTS])
        self._upper = np.array([names[n][1][9] for n in JOINTS])
        self._camera = self._links[CAMERA_LINK]
        # Geometry for the analytic IK seed, read from the URDF at the zero configuration.
        self._q = np.zeros(len(JOINTS))
        self._set_joints(self._q)
        pos = {n: self._link_pose(self._links[n])[:3, 3] for n in ("upper_arm", "forearm", "wrist")}
        cam = self._link_pose(self._camera)[:3, 3]
        self._shoulder_height = float(pos["upper_arm"][2])
        self._upper_len = float(np.linalg.norm(pos["forearm"] - pos["upper_arm"]))
        self._fore_len = float(np.linalg.norm(pos["wrist"] - pos["forearm"]))
        self._tool_len = float(np.linalg.norm(cam - pos["wrist"]))
        self._pose = self._link_pose(self._camera)

    def _load_wall(self, cache_dir: Path, texture: Path) -> None:
        p, cid = self._p, self._client
        mesh = mesh_file(cache_dir, radius(self.cfg), self._z0, self._z1)
        shape = p.createVisualShape(p.GEOM_MESH, fileName=str(mesh), physicsClientId=cid)
        self._wall = p.createMultiBody(baseMass=0, baseVisualShapeIndex=shape, physicsClientId=cid)
        tex = p.loadTexture(str(texture), physicsClientId=cid)
        if tex < 0:
            raise ConfigError(f"simulator.texture: PyBullet cannot load '{texture}'")
        p.changeVisualShape(self._wall, -1, textureUniqueId=tex, physicsClientId=cid)

    def grid_pose(self, row: float, col: float) -> np.ndarray:
        """The camera pose of (possibly fractional) grid cell (row, col): square to the wall,
        ``distance`` in front of it, image up along the axis."""
        cfg = self.cfg
        theta = np.radians(90.0 + ((cfg.columns - 1) / 2.0 - col) * cfg.col_step_deg)
        z = self._shoulder_height + ((cfg.rows - 1) / 2.0 - row) * cfg.row_step
        radial = np.array([np.cos(theta), np.sin(theta), 0.0])
        eye = (radius(cfg) - cfg.distance) * radial + [0.0, 0.0, z]
        return look_at(eye, eye + radial, np.array([0.0, 0.0, 1.0]))

    def _make_grid(self) -> list[GridView]:
        views = []
        for row in range(self.cfg.rows):
            for col in range(self.cfg.columns):
                target = self.grid_pose(row, col)
                q, residual = self._solve_ik(target)
                if residual > REACH_TOLERANCE:
                    raise ConfigError(
                        f"simulator: reference view {view_id(row, col)} is out of the arm's reach"
                        f" (pose residual {residual:.2g}); use fewer rows or columns, a smaller"
                        " row_step or col_step_deg, or another distance"
                    )
                views.append(GridView(view_id(row, col), target, row, col))
        self._set_joints(np.zeros(len(JOINTS)))
        self._set_joints(self._solve_ik(views[0].pose)[0])
        return views

    # -- kinematics --------------------------------------------------------------------------

    def _set_joints(self, q: np.ndarray) -> None:
        p, cid = self._p, self._client
        self._q = np.asarray(q, dtype=float).copy()
        for j, value in zip(self._joints, self._q, strict=True):
            p.resetJointState(self._robot, j, float(value), 0.0, physicsClientId=cid)
        self._pose = self._link_pose(self._camera)

    def _link_pose(self, link: int) -> np.ndarray:
        p, cid = self._p, self._client
        if link < 0:
            pos, orn = p.getBasePositionAndOrientation(self._robot, physicsClientId=cid)
        else:
            state = p.getLinkState(
                self._robot, link, computeForwardKinematics=True, physicsClientId=cid
            )
            pos, orn = state[4], state[5]
        return make_pose(Rotation.from_quat(orn).as_matrix(), np.array(pos))

    def _world_jacobian(self) -> np.ndarray:
        """6 x 5: world-frame linear and angular velocity of the camera frame per joint."""
        zeros = [0.0] * len(JOINTS)
        lin, ang = self._p.calculateJacobian(
            self._robot,
            self._camera,
            [0.0, 0.0, 0.0],
            self._q.tolist(),
            zeros,
            zeros,
            physicsClientId=self._client,
        )
        return np.vstack((np.asarray(lin), np.asarray(ang)))

    def camera_jacobian(self) -> np.ndarray:
        """6 x 5: the camera twist (camera frame, as :mod:`framework.types`) per unit joint
        velocity, at the current configuration."""
        R = self._pose[:3, :3]
        J = self._world_jacobian()
        return np.vstack((R.T @ J[:3], R.T @ J[3:]))

    def _scale(self) -> np.ndarray:
        """Row weights making a twist dimensionless: translation in working distances."""
        return np.array([1.0 / self._wd] * 3 + [1.0] * 3)

    def _analytic_seeds(self, target: np.ndarray) -> list[np.ndarray]:
        """Closed-form joint angles for a target the arm reaches exactly (camera in the arm's
        vertical plane), elbow up and elbow down; approximate otherwise."""
        p, z_axis, x_axis = target[:3, 3], target[:3, 2], target[:3, 0]
        yaw = float(np.arctan2(p[1], p[0]))
        radial = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        phi = float(np.arctan2(z_axis[2], z_axis @ radial))  # elevation of the optical axis
        tool = np.cos(phi) * radial + np.sin(phi) * np.array([0.0, 0.0, 1.0])
        wrist = p - self._tool_len * tool
        rho, dz = float(wrist @ radial), float(wrist[2] - self._shoulder_height)
        a, b = self._upper_len, self._fore_len
        d = np.clip(np.hypot(rho, dz), abs(a - b) + 1e-9, a + b - 1e-9)
        beta = float(np.arccos(np.clip((d * d - a * a - b * b) / (2 * a * b), -1.0, 1.0)))
        psi = float(np.arctan2(b * np.sin(beta), a + b * np.cos(beta)))
        x0 = np.array([np.sin(yaw), -np.cos(yaw), 0.0])  # camera x at zero roll
        roll = float(np.arctan2(np.cross(x0, x_axis) @ tool, x0 @ x_axis))
        seeds = []
        for sign in (1.0, -1.0):  # elbow up, elbow down
            q2 = float(np.arctan2(dz, rho)) + sign * psi
            q3 = -sign * beta
            seeds.append(np.array([yaw, q2, q3, phi - q2 - q3, roll]))
        return [np.clip(s, self._lower, self._upper) for s in seeds]

    def _pose_error(self, target: np.ndarray) -> np.ndarray:
        """World-frame error (translation / wd, rotation vector) from the camera to target."""
        dp = (target[:3, 3] - self._pose[:3, 3]) / self._wd
        dr = Rotation.from_matrix(target[:3, :3] @ self._pose[:3, :3].T).as_rotvec()
        return np.concatenate((dp, dr))

    def _solve_ik(self, target: np.ndarray, iterations: int = 50) -> tuple[np.ndarray, float]:
        """The configuration whose camera pose is nearest ``target`` (damped Gauss-Newton
        from each analytic seed, projected on the joint limits); returns it and the remaining
        pose error (norm of translation / wd and rotation in radians). Leaves the arm there.

        The elbow-up seed wins unless elbow-down gets measurably closer (PyBullet's forward
        kinematics are exact to about 1e-7), so the same pose always gives the same
        configuration, whatever the arm's state before."""
        best_q, best = self._q.copy(), np.inf
        W = self._scale()[:, None]
        for seed in self._analytic_seeds(target):
            self._set_joints(seed)
            e = self._pose_error(target)
            cost = float(np.linalg.norm(e))
            for _ in range(iterations):
                if cost < 1e-9:
                    break
                J = W * self._world_jacobian()
                dq = np.linalg.solve(J.T @ J + 1e-9 * np.eye(len(JOINTS)), J.T @ e)
                q_old = self._q
                self._set_joints(np.clip(q_old + dq, self._lower, self._upper))
                e = self._pose_error(target)
                previous, cost = cost, float(np.linalg.norm(e))
                if np.abs(self._q - q_old).max() < 1e-10 or cost > previous * (1 - 1e-6):
                    break
            if cost < best - 1e-6:
                best_q, best = self._q.copy(), cost
        self._set_joints(best_q)
        return best_q, best

    # -- Simulator ---------------------------------------------------------------------------

    @property
    def intrinsics(self) -> Intrinsics:
        return self._intrinsics

    @property
    def working_distance(self) -> float:
        return self._wd

    @property
    def joint_positions(self) -> np.ndarray:
        return self._q.copy()

    @property
    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        return self._lower.copy(), self._upper.copy()

    @property
    def client_id(self) -> int:
        return self._client

    def get_pose(self) -> np.ndarray:
        return self._pose.copy()

    def set_pose(self, pose: np.ndarray) -> None:
        """Move the arm to the reachable configuration nearest ``pose`` (inverse kinematics);
        the camera ends where the arm's forward kinematics put it. With ``keep_level`` the
        pose is first levelled (:func:`level`): the arm holds the camera level."""
        pose = np.asarray(pose, dtype=float)
        self._solve_ik(level(pose) if self.cfg.keep_level else pose)

    def set_joints(self, q: np.ndarray) -> None:
        """Put the arm at joint positions ``q`` (clamped to the limits)."""
        self._set_joints(np.clip(np.asarray(q, dtype=float), self._lower, self._upper))

    def _level_motions(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint velocities that keep the optical axis' elevation (the sum of the three pitch
        joints, see :meth:`_analytic_seeds`): the projection on them (5 x 5) and an orthonormal
        basis of them (5 x 4); the identity for both without ``keep_level``."""
        n = len(JOINTS)
        if not self.cfg.keep_level:
            return np.eye(n), np.eye(n)
        a = np.array([0.0, 1.0, 1.0, 1.0, 0.0])
        P = np.eye(n) - np.outer(a, a) / (a @ a)
        U, s, _ = np.linalg.svd(P)
        return P, U[:, s > 0.5]

    def twist_basis(self) -> np.ndarray:
        """The camera twists the joints produce (6 x 5), or with ``keep_level`` the four that
        keep the optical axis level (6 x 4)."""
        return self.camera_jacobian() @ self._level_basis

    def apply_twist(self, twist: np.ndarray, dt: float = 1.0) -> None:
        """Joint velocities ``q_dot = (J^T J + lambda^2 I)^-1 J^T twist`` (damped least squares
        on the camera-frame Jacobian, rows scaled to working distances and radians), integrated
        over ``dt`` in ``substeps`` steps. A joint that would pass its limit stops there and
        the rest of the motion is redistributed to the free joints. With ``keep_level`` the
        Jacobian is that of the joint motions keeping the optical axis level."""
        twist = np.asarray(twist, dtype=float) * dt / self.cfg.substeps
        W = self._scale()
        lam2 = self.cfg.damping**2
        P = self._level_projection
        for _ in range(self.cfg.substeps):
            J = W[:, None] * self.camera_jacobian() @ P
            goal = W * twist
            q = self._q.copy()
            free = np.ones(len(JOINTS), dtype=bool)
            dq = np.zeros(len(JOINTS))
            for _ in range(len(JOINTS)):
                Jf = J[:, free]
                dq_free = np.linalg.solve(Jf.T @ Jf + lam2 * np.eye(int(free.sum())), Jf.T @ goal)
                dq = np.zeros(len(JOINTS))
                dq[free] = dq_free
                new = q + dq
                over = free & ((new < self._lower) | (new > self._upper))
                if not over.any():
                    break
                clamped = np.clip(new, self._lower, self._upper)
                # The clamped joints move only to their limits; the others make up the rest.
                goal = goal - J[:, over] @ (clamped[over] - q[over])
                q[over] = clamped[over]
                free &= ~over
                if not free.any():
                    dq = np.zeros(len(JOINTS))
                    break
            # Joints clamped at a limit redistribute the motion over the free ones; keep the
            # whole step level (a no-op unless a joint was clamped).
            step = P @ (q + dq - self._q)
            self._set_joints(np.clip(self._q + step, self._lower, self._upper))

    def render(self) -> Frame:
        if self._client < 0:
            raise RuntimeError("cylinder: render() after close()")
        return render_unlit(
            self._p, self._client, self._intrinsics, self._pose, self._projection, self._wall
        )

    def reference_grid(self) -> list[GridView]:
        return list(self._grid)

    def named_poses(self) -> dict[str, np.ndarray]:
        return {"upper_left": self._grid[0].pose.copy(), "lower_right": self._grid[-1].pose.copy()}

    def random_pose(self, rng: np.random.Generator) -> np.ndarray:
        """A reachable camera pose anywhere over the grid: a random cell position, the wall
        distance +-10%, tilted by up to 4 degrees (with ``keep_level``, about the vertical
        only) and rolled by up to 10, then moved to the nearest configuration the arm
        reaches."""
        cfg = self.cfg
        row = rng.uniform(0.0, cfg.rows - 1)
        col = rng.uniform(0.0, cfg.columns - 1)
        pose = self.grid_pose(row, col)
        shift = make_pose(np.eye(3), [0.0, 0.0, rng.uniform(-0.1, 0.1) * cfg.distance])
        axis = np.array([*rng.normal(size=2), 0.0])
        if cfg.keep_level:
            axis[0] = 0.0  # the camera's x axis is horizontal at a grid pose: no pitch
        tilt = Rotation.from_rotvec(axis / np.linalg.norm(axis) * np.radians(rng.uniform(0, 4)))
        roll = Rotation.from_rotvec([0.0, 0.0, np.radians(rng.uniform(-10.0, 10.0))])
        self.set_pose(pose @ shift @ make_pose((tilt * roll).as_matrix(), np.zeros(3)))
        return self.get_pose()

    def save_state(self) -> Any:
        return self._q.copy()

    def restore_state(self, state: Any) -> None:
        self._set_joints(np.asarray(state, dtype=float))

    def content_key(self) -> dict[str, str]:
        """Digests of the panorama's pixels and of the URDF: a rebuilt panorama or an edited
        arm invalidates the taught views and the training runs."""
        image = cv2.imread(str(self._texture_path), cv2.IMREAD_COLOR)
        return {
            "texture": digest(image.shape, hashlib.sha256(image.tobytes()).hexdigest()),
            "urdf": digest(urdf_path().read_text()),
        }

    def scene_description(self) -> dict[str, Any]:
        """The wall as a vertex-coloured mesh (colours sampled from the panorama) and the
        arm's link names, for a recorder."""
        image = cv2.imread(str(self._texture_path), cv2.IMREAD_COLOR)
        image = cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
        n_around, n_up = 360, 80
        u = np.linspace(0.0, 1.0, n_around + 1)
        t = np.linspace(0.0, 1.0, n_up + 1)
        uu, tt = np.meshgrid(u, t)
        theta = np.pi * (1.0 - uu)
        r = radius(self.cfg)
        vertices = np.stack(
            (r * np.cos(theta), r * np.sin(theta), self._z0 + (self._z1 - self._z0) * tt), axis=-1
        ).reshape(-1, 3)
        small = cv2.resize(image, (n_around + 1, n_up + 1), interpolation=cv2.INTER_AREA)
        colours = small[::-1].reshape(-1, 3)  # row 0 of the image is the top of the wall
        idx = np.arange((n_up + 1) * (n_around + 1)).reshape(n_up + 1, n_around + 1)
        a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
        c, d = idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
        triangles = np.concatenate((np.stack((a, b, c), 1), np.stack((a, c, d), 1)))
        return {
            "meshes": [
                {
                    "name": "semi_cylinder",
                    "vertices": vertices.astype(np.float32),
                    "triangles": triangles.astype(np.uint32),
                    "vertex_colors": colours.astype(np.uint8),
                }
            ],
            "chain": list(CHAIN),
        }

    def scene_state(self) -> dict[str, np.ndarray]:
        """The arm's link frames (world), base to tool, in kinematic-chain order."""
        return {name: self._link_pose(self._links[name]) for name in CHAIN}

    def close(self) -> None:
        if getattr(self, "_client", -1) >= 0:
            self._p.disconnect(physicsClientId=self._client)
            self._client = -1


def create(cfg: CylinderConfig, cache_dir: Path, **_: object) -> CylinderSimulator:
    """Semi-cylinder seen from a camera on a 5-DOF Katana-like arm (PyBullet, section IV-B)."""
    return CylinderSimulator(cfg, Path(cache_dir))


@hookimpl
def register_simulators(register):
    register("cylinder", create, config=CylinderConfig)
