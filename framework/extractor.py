"""The feature-extractor interface: image -> keypoints with orientation, scale, descriptor.

:meth:`Extractor.detect` sees one image on its own (teach-in, the view graph, training
starts). The servo loop's camera delivers a sequence: :meth:`Extractor.follow` is given its
frames in order, and :meth:`Extractor.restart` says the sequence broke (a new transition, a
restored state). A detector treats both alike; a tracker (``sift_klt``) follows keypoints
between detections.
"""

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

    def follow(self, frame: Frame) -> Features:
        """Keypoints of the next frame of the camera's sequence (the servo loop's)."""
        return self.detect(frame)

    def restart(self) -> None:  # noqa: B027 (optional: a detector keeps no sequence)
        """The sequence broke: the next frame :meth:`follow` sees follows nothing."""
