"""The feature-extractor interface: image -> keypoints with orientation, scale, descriptor."""

from __future__ import annotations

from abc import ABC, abstractmethod

from framework.types import Features, Frame


class Extractor(ABC):
    """Base class of every extractor plugin.

    ``norm`` is the OpenCV norm type used to compare descriptors (``cv2.NORM_L2`` for float
    descriptors such as SIFT, ``cv2.NORM_HAMMING`` for binary ones such as ORB).
    """

    norm: int

    @abstractmethod
    def detect(self, frame: Frame) -> Features:
        """Keypoints of one frame. Orientations are radians in the image frame (from +u
        towards +v), scales are keypoint diameters in pixels."""
