"""``image``: occlusion, noise, blur, brightness and contrast changes and dropped frames, each
drawn anew every frame from the run's seed (OpenCV and numpy). ``none``: every frame as it is.

* ``occlusion``: a fraction of the image covered by ``blocks`` opaque rectangles of random
  grey levels at random places (a hand, a cable, a passing object).
* ``noise_sigma``: additive Gaussian noise, grey levels (sensor noise).
* ``blur_px``: Gaussian blur of that sigma, pixels (defocus, motion).
* ``brightness`` (added, grey levels) and ``contrast`` (a factor about mid-grey): lighting.
* ``drop``: the probability that a frame does not arrive (the loop uses the last one again).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from framework import hookimpl
from framework.errors import check_range
from framework.perturbation import Perturbation
from framework.types import Frame


@dataclass
class ImageConfig:
    occlusion: float = 0.0
    blocks: int = 6
    noise_sigma: float = 0.0
    blur_px: float = 0.0
    brightness: float = 0.0
    contrast: float = 1.0
    drop: float = 0.0
    seed: int = 0

    def check(self) -> None:
        check_range("perturbation.occlusion", self.occlusion, 0.0, 0.9)
        check_range("perturbation.blocks", self.blocks, 1, 100)
        check_range("perturbation.noise_sigma", self.noise_sigma, 0.0, 100.0)
        check_range("perturbation.blur_px", self.blur_px, 0.0, 20.0)
        check_range("perturbation.brightness", self.brightness, -255.0, 255.0)
        check_range("perturbation.contrast", self.contrast, 0.0, 10.0)
        check_range("perturbation.drop", self.drop, 0.0, 0.9)
        check_range("perturbation.seed", self.seed, 0, None)


class ImagePerturbation(Perturbation):
    def __init__(self, cfg: ImageConfig):
        self.cfg = cfg
        self.reset(0)

    def reset(self, seed: int) -> None:
        self.rng = np.random.default_rng([self.cfg.seed, int(seed)])

    def apply(self, frame: Frame) -> Frame | None:
        cfg, rng = self.cfg, self.rng
        if cfg.drop and rng.random() < cfg.drop:
            return None
        image = frame.image.astype(np.float32)
        if cfg.blur_px > 0:
            image = cv2.GaussianBlur(image, (0, 0), cfg.blur_px)
        if cfg.contrast != 1.0 or cfg.brightness:
            image = (image - 127.5) * cfg.contrast + 127.5 + cfg.brightness
        if cfg.occlusion > 0:
            h, w = image.shape[:2]
            area = cfg.occlusion * h * w / cfg.blocks
            for _ in range(cfg.blocks):
                aspect = np.exp(rng.uniform(np.log(0.5), np.log(2.0)))
                bw = int(min(w, max(1, round(np.sqrt(area * aspect)))))
                bh = int(min(h, max(1, round(area / bw))))
                x, y = rng.integers(0, w - bw + 1), rng.integers(0, h - bh + 1)
                image[y : y + bh, x : x + bw] = rng.uniform(0, 255)
        if cfg.noise_sigma > 0:
            image = image + rng.normal(0.0, cfg.noise_sigma, image.shape).astype(np.float32)
        out = np.clip(np.rint(image), 0, 255).astype(np.uint8)
        return Frame(out, frame.mask)


class NoPerturbation(Perturbation):
    def reset(self, seed: int) -> None:
        return None

    def apply(self, frame: Frame) -> Frame:
        return frame


def create_image(cfg: ImageConfig, **_: object) -> ImagePerturbation:
    """Occlusion, noise, blur, lighting and dropped frames, seeded."""
    return ImagePerturbation(cfg)


def create_none(cfg: None, **_: object) -> NoPerturbation:
    """Every frame as the camera renders it."""
    return NoPerturbation()


@hookimpl
def register_perturbations(register):
    register("image", create_image, config=ImageConfig)
    register("none", create_none)
