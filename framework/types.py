"""Public data types that flow through the servo loop.

Data flows one way: simulator -> :class:`Frame` -> extractor -> :class:`Features` ->
matcher -> :class:`MatchedSet` -> moments -> controller -> twist -> simulator.

Conventions used everywhere in the framework:

* A pose is a 4x4 homogeneous matrix ``T_wc`` mapping camera coordinates to world coordinates.
* The camera frame is OpenCV's: x to the right of the image, y down, z along the optical axis.
* A twist is ``(vx, vy, vz, wx, wy, wz)`` in the camera frame, metres and radians per control
  period.
* Image positions are pixels; the moments use normalised coordinates
  ``x = (u - cx) / fx``, ``y = (v - cy) / fy`` (see :meth:`Intrinsics.normalise`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of an ideal (distortion-free) camera."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float) -> Intrinsics:
        """Square pixels, principal point at the image centre, horizontal field of view."""
        f = 0.5 * width / np.tan(np.radians(hfov_deg) / 2.0)
        return cls(width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0)

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def normalise(self, uv: np.ndarray) -> np.ndarray:
        """Pixels (n, 2) -> normalised image coordinates (n, 2)."""
        uv = np.asarray(uv, dtype=float)
        return np.column_stack(((uv[:, 0] - self.cx) / self.fx, (uv[:, 1] - self.cy) / self.fy))


@dataclass
class Frame:
    """One rendered camera image.

    ``image`` is RGB uint8 (h, w, 3). ``mask`` (h, w) bool marks pixels that show the object;
    extractors keep away from its border (a sphere's limb makes unstable keypoints). ``None``
    means every pixel shows the object.
    """

    image: np.ndarray
    mask: np.ndarray | None = None


@dataclass(frozen=True)
class Tracks:
    """Where followed keypoints came from: keypoint i of a followed frame is keypoint
    ``ids[i]`` of detection ``generation`` (a number no other detection of the process has),
    tracked since. A matcher that matched that detection against a reference view can keep
    the match of each keypoint instead of matching descriptors again."""

    generation: int
    ids: np.ndarray


@dataclass
class Features:
    """Keypoints of one image: positions (n, 2) in pixels, orientations (n,) in radians,
    scales (n,) in pixels (keypoint diameter) and descriptors (n, d). ``tracks``: set by an
    extractor that follows keypoints from frame to frame (``None``: detected independently)."""

    positions: np.ndarray
    angles: np.ndarray
    scales: np.ndarray
    descriptors: np.ndarray
    tracks: Tracks | None = None

    def __len__(self) -> int:
        return int(self.positions.shape[0])

    @cached_property
    def small_integer_descriptors(self) -> bool:
        """Whether the descriptors are integers of at most 255 with squared norms below 2^21
        (SIFT's: 0-255, norms about 512): exact in bfloat16, their distances exact in float32
        (:mod:`framework.matching`)."""
        return small_integers(self.descriptors)

    @classmethod
    def empty(cls, descriptor_size: int = 128, dtype: type = np.float32) -> Features:
        return cls(
            np.zeros((0, 2)), np.zeros(0), np.zeros(0), np.zeros((0, descriptor_size), dtype)
        )


def small_integers(descriptors: np.ndarray) -> bool:
    """See :attr:`Features.small_integer_descriptors` (rows of ``descriptors``, any leading
    axes)."""
    d = np.asarray(descriptors, np.float32)
    return bool(
        np.all(d == np.round(d))
        and np.abs(d).max(initial=0) <= 255
        and (d * d).sum(axis=-1).max(initial=0) < 2.0**21
    )


@dataclass
class MatchedSet:
    """Correspondences between a current image and a reference view.

    Row i of the current arrays matches row i of the reference arrays; ``ref_index`` gives the
    index of each match in the reference view's :class:`Features`, so that the same physical
    feature can be followed from step to step. Positions are normalised image coordinates.
    """

    positions: np.ndarray
    angles: np.ndarray
    scales: np.ndarray
    ref_positions: np.ndarray
    ref_angles: np.ndarray
    ref_scales: np.ndarray
    ref_index: np.ndarray

    def __len__(self) -> int:
        return int(self.positions.shape[0])

    def subset(self, keep: np.ndarray) -> MatchedSet:
        return MatchedSet(
            self.positions[keep],
            self.angles[keep],
            self.scales[keep],
            self.ref_positions[keep],
            self.ref_angles[keep],
            self.ref_scales[keep],
            self.ref_index[keep],
        )


@dataclass
class ReferenceView:
    """A taught reference view: where it was taken, what it saw, how its moments move.

    ``interaction`` is the 6x6 interaction matrix L of the moment vector (eq. 1-3) at this view,
    d e / d t = L @ twist, estimated at teach-in. ``depths`` (n,) are the depths (metres, along
    the optical axis) of the view's keypoints, triangulated at teach-in
    (:mod:`framework.depth`); ``None``: unknown.
    """

    id: str
    pose: np.ndarray
    image: np.ndarray
    features: Features
    interaction: np.ndarray = field(default_factory=lambda: np.eye(6))
    depths: np.ndarray | None = None


@dataclass
class GridView:
    """A reference-view pose offered by a scene, with a stable id that configs can name."""

    id: str
    pose: np.ndarray
    row: int = 0
    col: int = 0
