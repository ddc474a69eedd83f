"""``epipolar``: a two-phase controller, the rotation from the epipolar geometry far from the
view and point-feature IBVS near it.

Why: the moments' interaction matrix is ill-conditioned (f_alpha ~ -2 f_y, f_beta ~ -2 f_x).
Far from a view, ``L^+ e`` along its weak directions is badly wrong (the camera swings
sideways and loses the features), and near the view the same directions make the moments law
stall a degree or two off. The matched keypoints say more than their moments:

* **Far phase.** The essential matrix of the matched keypoints (known intrinsics, RANSAC;
  ``cv2.findEssentialMat``, ``cv2.recoverPose``) gives the rotation ``R`` between the current
  and the reference camera, ``omega = lambda theta-u(R)``. The translation comes from the
  moments' centroid and scale rows (eq. 1-2) with the rotation's effect taken out through the
  blocks of L: ``v = L_tv^-1 (-lambda e_xyz - L_tw omega)`` (on an arm: the achievable twist
  that best makes both, :func:`framework.controller.solve_in_subspace`). E is trusted with
  ``min_inliers`` RANSAC inliers whose pose puts them in front of both cameras, and only while
  its roll agrees with the keypoints' own change of orientation (f_gamma of eq. 1, within
  ``roll_agreement_deg``): from few inliers E can be far off (a 15-match edge with 105
  degrees of roll gave a first estimate 91 degrees wrong), and the SIFT orientations measure
  the roll independently.
* **Few matches** (fewer than ``min_inliers``, on the globe's ocean and two grid steps apart):
  E is not trusted, and point IBVS this far from the view turns the camera the wrong way (an
  edge of 10 matches from 30 degrees south to the pole was lost with 95 degrees of rotation
  error). The rotation then comes from the pose of the current camera against the reference
  keypoints at their taught depths (PnP, ``cv2.solvePnPRansac``, ``pnp_min_inliers`` inliers
  within ``pnp_px``), checked against f_gamma in the same way, and the translation from the
  derotated moments as before. A cycle with neither uses the near law.
* **Hand-over**, latched, decided by E itself: E's rotation below ``handover_rotation_deg`` and
  the derotated parallax (the image motion left once R is undone, about t/Z) below
  ``handover_parallax``, or E degenerate: enough RANSAC inliers, but the pose recovered from
  it puts fewer than half of them in front of both cameras (the image motion is a rotation's;
  on the globe this happens within a few hundredths of the working distance, where the
  weak pair x-translation / y-rotation of the moments leaves almost no parallax), while the
  keypoints lie within the hand-over's image motion of their reference positions (median
  displacement below ``handover_rotation_deg`` in radians plus ``handover_parallax``). E
  degenerates near the view (pure rotation, small baseline), so it never meets a tight
  tolerance on its own; far from the view a degenerate E comes from a few chance inliers
  (an edge of 51 degrees and 120 degrees of roll gave one in its first cycle) and is a cycle
  without a trusted E.
* **Near phase.** Point IBVS on all matched keypoints, ``v = -lambda L_s*^+ (s - s*)``, with
  ``L_s*`` the interaction matrix of normalised image points at the reference positions and
  depths ``Z*`` of the keypoints (triangulated at teach-in, :mod:`framework.depth`). It
  separates x-translation from y-rotation, which the moments do not.

Arrival is the points' first-order offset ``L_s*^+ (s - s*)``, in any cycle that is not a
far-phase one (the near phase, or a cycle with neither a trusted E nor a PnP rotation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from framework import hookimpl
from framework.controller import Command, Controller, check_gain, saturate, solve_in_subspace
from framework.errors import ConfigError, check_range
from framework.types import Intrinsics, MatchedSet, ReferenceView


@dataclass
class EpipolarConfig:
    """The two-phase controller; lengths are fractions of the working distance."""

    gain: float = 0.3
    #: twist saturation per control period (one common factor)
    max_translation: float = 0.05
    max_rotation_deg: float = 4.0
    #: RANSAC threshold of the essential matrix, pixels
    ransac_px: float = 1.0
    #: fewest RANSAC inliers for which E's rotation is trusted (far phase) ...
    min_inliers: int = 12
    #: ... and only while its roll agrees within this many degrees with the keypoints' own
    #: change of orientation (f_gamma, eq. 1): two independent measures of the same rotation
    roll_agreement_deg: float = 20.0
    #: hand over to point IBVS when E's rotation is below this (degrees) ...
    handover_rotation_deg: float = 1.5
    #: ... and the derotated parallax (normalised image units, about t / Z) below this
    handover_parallax: float = 0.02
    #: fewer than ``min_inliers`` matches: E's rotation replaced by that of the camera's pose
    #: from the reference keypoints at their taught depths (PnP) with this many RANSAC
    #: inliers (0: never; the near law instead) ...
    pnp_min_inliers: int = 6
    #: ... within this reprojection threshold, pixels
    pnp_px: float = 2.0
    #: an arm (fewer motions than the far phase's six rows): weigh each row by the inverse of
    #: its norm
    normalise_rows: bool = True

    def check(self) -> None:
        positive = (
            "gain",
            "max_translation",
            "max_rotation_deg",
            "ransac_px",
            "handover_rotation_deg",
            "handover_parallax",
            "roll_agreement_deg",
            "pnp_px",
        )
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"controller.{name}: {value:g}; allowed: a finite number > 0")
        check_gain(self.gain)
        for name in ("max_rotation_deg", "handover_rotation_deg", "roll_agreement_deg"):
            check_range(f"controller.{name}", getattr(self, name), 0, 180, low_open=True)
        if self.min_inliers < 5:
            raise ConfigError(
                f"controller.min_inliers: {self.min_inliers}; allowed: 5 or more (an essential "
                "matrix needs five correspondences)"
            )
        if 0 < self.pnp_min_inliers < 6:
            raise ConfigError(
                f"controller.pnp_min_inliers: {self.pnp_min_inliers}; allowed: 0 (no PnP) or "
                "6 or more (a pose from fewer points has no check left)"
            )


def point_interaction(positions: np.ndarray, depths: np.ndarray) -> np.ndarray:
    """The interaction matrix (2n x 6) of normalised image points ``(x, y)`` at depths ``Z``:
    rows ``[-1/Z, 0, x/Z, xy, -(1+x^2), y]`` and ``[0, -1/Z, y/Z, 1+y^2, -xy, -x]`` per point,
    so that ``d s / dt = L_s @ twist`` for the camera twist (v, omega) in its own frame."""
    x, y = positions[:, 0], positions[:, 1]
    inv = 1.0 / depths
    zero = np.zeros_like(x)
    Lx = np.column_stack((-inv, zero, x * inv, x * y, -(1 + x * x), y))
    Ly = np.column_stack((zero, -inv, y * inv, 1 + y * y, -x * y, -x))
    return np.stack((Lx, Ly), axis=1).reshape(-1, 6)


@dataclass
class Epipole:
    """What the essential matrix says about the current camera: ``rotvec`` the rotation that
    brings it to the reference orientation (theta-u, in its own frame), ``parallax`` the
    median image displacement of the inliers once that rotation is undone. ``degenerate``: the
    RANSAC inliers were enough, but fewer than half of them lie in front of both cameras for
    the pose recovered from E: the image motion is a rotation's, the baseline too small to
    tell a translation (``rotvec`` and ``parallax`` are then meaningless)."""

    rotvec: np.ndarray
    parallax: float
    inliers: int
    degenerate: bool = False
    #: the median image displacement of the RANSAC inliers from their reference positions
    motion: float = 0.0


def relative_rotation(
    ref: np.ndarray, cur: np.ndarray, threshold: float, min_inliers: int
) -> Epipole | None:
    """The rotation from the current to the reference camera from the essential matrix of
    matched normalised points (``None``: too few points or inliers to trust it).

    ``cv2.recoverPose`` returns ``R, t`` with ``X_cur = R X_ref + t``; the camera turned by
    ``R`` in its own frame faces as the reference camera does, so ``theta-u(R)`` is the
    rotation to make."""
    if len(ref) < min_inliers:
        return None
    K = np.eye(3)
    p_ref = np.ascontiguousarray(ref, dtype=np.float64)
    p_cur = np.ascontiguousarray(cur, dtype=np.float64)
    try:
        E, mask = cv2.findEssentialMat(p_ref, p_cur, K, cv2.RANSAC, 0.999, threshold)
        if E is None or mask is None or E.shape[0] < 3:
            return None
        ransac = int(mask.sum())
        if ransac < min_inliers:
            return None
        count, R, _, pose_mask = cv2.recoverPose(E[:3], p_ref, p_cur, K, mask=mask.copy())
    except cv2.error:  # a degenerate sample (the five-point solver's polynomial vanishes)
        return None
    keep = pose_mask.ravel() > 0
    if 2 * int(keep.sum()) < ransac:
        inlier = mask.ravel() > 0
        motion = float(np.median(np.linalg.norm(p_cur[inlier] - p_ref[inlier], axis=1)))
        return Epipole(np.zeros(3), 0.0, int(keep.sum()), degenerate=True, motion=motion)
    if int(keep.sum()) < min_inliers:
        return None
    rotvec = cv2.Rodrigues(R)[0].ravel()
    b = np.column_stack((p_cur[keep], np.ones(int(keep.sum())))) @ R  # rows: R^T b_cur
    derotated = b[:, :2] / b[:, 2:3]
    parallax = float(np.median(np.linalg.norm(derotated - p_ref[keep], axis=1)))
    return Epipole(rotvec, parallax, int(keep.sum()))


def pose_rotation(
    ref: np.ndarray, cur: np.ndarray, depths: np.ndarray, threshold: float, min_inliers: int
) -> tuple[np.ndarray, np.ndarray] | None:
    """The current camera's pose against the reference keypoints at their depths (PnP with
    RANSAC on normalised points): ``(rotvec, t)`` with ``X_cur = R X_ref + t``, so
    ``theta-u(R)`` is the rotation to make, as from :func:`relative_rotation`; ``None`` with
    fewer than ``min_inliers`` inliers within ``threshold`` (normalised units)."""
    if len(ref) < min_inliers:
        return None
    points = np.column_stack((ref * depths[:, None], depths)).astype(np.float64)
    image = np.ascontiguousarray(cur, dtype=np.float64)
    try:
        ok, rvec, tvec, inliers = cv2.solvePnPRansac(
            points,
            image,
            np.eye(3),
            None,
            iterationsCount=200,
            reprojectionError=threshold,
            confidence=0.999,
        )
    except cv2.error:  # a degenerate sample
        return None
    if not ok or inliers is None or len(inliers) < min_inliers:
        return None
    return rvec.ravel(), tvec.ravel()


class EpipolarController(Controller):
    """Far: E's rotation and the derotated moments; near (latched): point IBVS."""

    def __init__(self, cfg: EpipolarConfig, working_distance: float, intrinsics: Intrinsics):
        self.cfg = cfg
        self.wd = working_distance
        self._max_v = cfg.max_translation * working_distance
        self._max_w = np.radians(cfg.max_rotation_deg)
        self._threshold = cfg.ransac_px / intrinsics.fx
        self._pnp_threshold = cfg.pnp_px / intrinsics.fx
        #: the image motion within which a degenerate E means the view is near
        self._near_motion = np.radians(cfg.handover_rotation_deg) + cfg.handover_parallax
        self.near = False

    def reset(self) -> None:
        self.near = False

    def depths(self, matched: MatchedSet, view: ReferenceView) -> np.ndarray:
        if view.depths is None:
            return np.full(len(matched), self.wd)
        return np.asarray(view.depths, dtype=float)[matched.ref_index]

    def agrees(self, epi: Epipole, error: np.ndarray) -> bool:
        """Whether E's roll (the rotation vector's optical-axis part, which is the roll to
        make) matches f_gamma, the mean change of the keypoints' orientations (eq. 1), within
        ``roll_agreement_deg``: a wrong E from few or clustered inliers is caught by the
        keypoints themselves."""
        return self._roll_agrees(epi.rotvec, error)

    def _roll_agrees(self, rotvec: np.ndarray, error: np.ndarray) -> bool:
        gap = (rotvec[2] - error[5] + np.pi) % (2 * np.pi) - np.pi
        return bool(abs(np.degrees(gap)) <= self.cfg.roll_agreement_deg)

    def few_matches_rotation(
        self, matched: MatchedSet, error: np.ndarray, view: ReferenceView
    ) -> np.ndarray | None:
        """The rotation to make from PnP on the taught depths, when E has too few matches:
        ``None`` without ``pnp_min_inliers`` inliers, when its roll disagrees with f_gamma,
        or when the pose is within the hand-over's tolerances (the near law's)."""
        cfg = self.cfg
        if cfg.pnp_min_inliers == 0:
            return None
        pose = pose_rotation(
            matched.ref_positions,
            matched.positions,
            self.depths(matched, view),
            self._pnp_threshold,
            cfg.pnp_min_inliers,
        )
        if pose is None or not self._roll_agrees(pose[0], error):
            return None
        rotvec, t = pose
        near = np.degrees(np.linalg.norm(rotvec)) < cfg.handover_rotation_deg and (
            np.linalg.norm(t) / self.wd < cfg.handover_parallax
        )
        return None if near else rotvec

    def point_offset(
        self, matched: MatchedSet, view: ReferenceView, basis: np.ndarray
    ) -> np.ndarray:
        """``B (L_s* B)^+ (s - s*)``: the camera displacement from the view to first order."""
        L = point_interaction(matched.ref_positions, self.depths(matched, view))
        e = (matched.positions - matched.ref_positions).ravel()
        return solve_in_subspace(L, e, basis, normalise_rows=False)

    def command(
        self, matched: MatchedSet, error: np.ndarray, view: ReferenceView, basis: np.ndarray
    ) -> Command:
        cfg = self.cfg
        offset = self.point_offset(matched, view, basis)
        if not self.near:
            rotvec = None
            epi = relative_rotation(
                matched.ref_positions, matched.positions, self._threshold, cfg.min_inliers
            )
            if epi is None:  # too few matches or inliers for E
                rotvec = self.few_matches_rotation(matched, error, view)
            elif not epi.degenerate and not self.agrees(epi, error):
                pass  # E's rotation contradicts the keypoints' orientations
            elif epi.degenerate and epi.motion > self._near_motion:
                pass  # degenerate far from the view: chance inliers, not a small baseline
            else:
                small = np.degrees(np.linalg.norm(epi.rotvec)) < cfg.handover_rotation_deg
                self.near = epi.degenerate or bool(small and epi.parallax < cfg.handover_parallax)
                if not self.near:
                    rotvec = epi.rotvec
            if rotvec is not None:
                L = view.interaction
                A = np.vstack((L[:3], np.hstack((np.zeros((3, 3)), np.eye(3)))))
                b = np.concatenate((-cfg.gain * error[:3], cfg.gain * rotvec))
                twist = solve_in_subspace(A, b, basis, cfg.normalise_rows)
                return Command(saturate(twist, self._max_v, self._max_w), offset, False, "far")
        twist = saturate(-cfg.gain * offset, self._max_v, self._max_w)
        return Command(twist, offset, True, "near" if self.near else "points")


def create(
    cfg: EpipolarConfig, working_distance: float = 1.0, intrinsics: Intrinsics | None = None, **_
) -> EpipolarController:
    """Two phases: E's rotation with derotated moments far, point IBVS near."""
    if intrinsics is None:
        raise ConfigError("controller 'epipolar' needs the camera's intrinsics")
    return EpipolarController(cfg, working_distance, intrinsics)


@hookimpl
def register_controllers(register):
    register("epipolar", create, config=EpipolarConfig)
