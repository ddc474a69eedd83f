"""The simulator interface: a camera that renders what it sees and moves by a twist.

A simulator is a plugin (see :mod:`framework.hookspecs`). It serves a free camera as well as a
camera carried by a robot arm: the loop only renders, reads and sets the camera pose, applies a
twist for one control period, and saves and restores the whole state (for look-ahead such as
the oracle estimator).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from framework.geometry import apply_twist, random_perturbation
from framework.types import Frame, GridView, Intrinsics

#: The largest image a simulator renders, in pixels across (a 20000-pixel-wide image would
#: allocate gigabytes before anything failed).
MAX_IMAGE = 4096


class Simulator(ABC):
    """Base class of every simulator plugin."""

    #: Which twist components the camera can actually produce (vx, vy, vz, wx, wy, wz).
    #: A free camera has all six. A mask serves only when a missing motion is a camera axis;
    #: a backend whose achievable motions are a general subspace overrides :meth:`twist_basis`.
    controllable: tuple[bool, ...] = (True,) * 6

    @property
    @abstractmethod
    def intrinsics(self) -> Intrinsics:
        """The camera's intrinsics (fixed for the simulator's life)."""

    @property
    @abstractmethod
    def working_distance(self) -> float:
        """Camera-to-surface distance at the reference views, in metres.

        Tolerances and perturbations in configs are fractions of it, so one config serves
        scenes of any size.
        """

    @abstractmethod
    def render(self) -> Frame:
        """Render the current camera view."""

    @abstractmethod
    def get_pose(self) -> np.ndarray:
        """The camera pose T_wc (4x4)."""

    @abstractmethod
    def set_pose(self, pose: np.ndarray) -> None:
        """Place the camera (teleport: no dynamics)."""

    @abstractmethod
    def reference_grid(self) -> list[GridView]:
        """Poses of the scene's reference-view grid, each with a stable id."""

    def apply_twist(self, twist: np.ndarray, dt: float = 1.0) -> None:
        """Move the camera by a twist in its own frame for one control period ``dt``."""
        self.set_pose(apply_twist(self.get_pose(), twist, dt))

    def twist_basis(self) -> np.ndarray:
        """The camera twists the camera can produce at its current pose, as the columns of a
        6 x k matrix (camera frame; any basis of the subspace). The controller and teach-in
        work in these directions only. By default the axes :attr:`controllable` marks; a
        robot arm returns its camera-frame Jacobian (a column per joint)."""
        return np.eye(6)[:, np.asarray(self.controllable, dtype=bool)]

    def random_pose(self, rng: np.random.Generator) -> np.ndarray:
        """A random camera pose in the scene's task space, from which the object is in view
        (the starts of training runs). By default a random grid view, displaced a little."""
        grid = self.reference_grid()
        view = grid[int(rng.integers(len(grid)))]
        return view.pose @ random_perturbation(rng, 0.1 * self.working_distance, 5.0)

    def named_poses(self) -> dict[str, np.ndarray]:
        """Poses a task may name instead of a grid id (e.g. ``north_pole``)."""
        return {}

    def save_state(self) -> Any:
        """An opaque snapshot of everything that moves."""
        return self.get_pose().copy()

    def restore_state(self, state: Any) -> None:
        """Return to a snapshot taken by :meth:`save_state`."""
        self.set_pose(np.asarray(state))

    def content_key(self) -> Any:
        """What changes the camera's images beyond the simulator's config (e.g. a digest of a
        generated texture or of a robot model), JSON-able; part of the cache key of everything
        taught or trained in the scene. ``None``: the config says it all."""
        return None

    def scene_description(self) -> dict[str, Any]:
        """What a recorder needs to draw the static scene in 3D: ``{"sphere_radius": r}``
        (optionally ``"sphere_center"``) and/or ``{"meshes": [{"name", "vertices" (n, 3),
        "triangles" (m, 3), optional "vertex_colors" (n, 3) uint8}]}``."""
        return {}

    def scene_state(self) -> dict[str, np.ndarray]:
        """The scene's moving parts now, e.g. a robot's link frames: ``{name: T_world_link}``
        (4x4), in kinematic-chain order (a recorder draws them as a chain). Empty for a free
        camera."""
        return {}

    def close(self) -> None:  # noqa: B027 (optional: most backends hold nothing)
        """Release backend resources."""

    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
