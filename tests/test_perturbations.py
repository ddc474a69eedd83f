"""Image perturbations (plugins/perturbations/image.py): what they do to a frame, seeded, and
the loop's handling of a dropped frame."""

from __future__ import annotations

import numpy as np
import pytest

from framework.errors import ConfigError
from framework.types import Frame
from plugins.perturbations.image import ImageConfig, ImagePerturbation

GREY = Frame(np.full((240, 320, 3), 128, np.uint8))


def perturbed(**settings) -> ImagePerturbation:
    p = ImagePerturbation(ImageConfig(**settings))
    p.reset(7)
    return p


def test_occlusion_covers_about_the_fraction_asked():
    image = np.random.default_rng(0).integers(0, 255, (240, 320, 3), dtype=np.uint8)
    out = perturbed(occlusion=0.3, blocks=6).apply(Frame(image)).image
    changed = np.any(out != image, axis=2).mean()
    assert 0.2 < changed <= 0.31  # blocks may overlap, never more than asked


def test_noise_has_the_sigma_asked():
    out = perturbed(noise_sigma=5.0).apply(GREY).image.astype(float)
    assert abs(out.std() - 5.0) < 0.2 and abs(out.mean() - 128) < 0.2


def test_brightness_contrast_and_blur():
    assert perturbed(brightness=20).apply(GREY).image.mean() == pytest.approx(148, abs=0.6)
    ramp = Frame(
        np.tile(np.linspace(0, 255, 320).astype(np.uint8), (240, 1))[..., None].repeat(3, 2)
    )
    flat = perturbed(contrast=0.5).apply(ramp).image
    assert flat.std() == pytest.approx(ramp.image.std() * 0.5, rel=0.02)
    edge = np.zeros((240, 320, 3), np.uint8)
    edge[:, 160:] = 255
    blurred = perturbed(blur_px=3.0).apply(Frame(edge)).image
    assert 0 < blurred[120, 160, 0] < 255 and blurred[120, 0, 0] == 0


def test_the_same_seed_gives_the_same_perturbations_and_another_does_not():
    a, b = perturbed(occlusion=0.2, noise_sigma=3), perturbed(occlusion=0.2, noise_sigma=3)
    assert np.array_equal(a.apply(GREY).image, b.apply(GREY).image)
    b.reset(8)
    assert not np.array_equal(a.apply(GREY).image, b.apply(GREY).image)


def test_dropped_frames_are_none_at_the_rate_asked():
    p = perturbed(drop=0.3)
    dropped = sum(p.apply(GREY) is None for _ in range(2000))
    assert 500 < dropped < 700


def test_the_loop_uses_the_last_frame_again_when_one_is_dropped():
    from framework.loop import Loop

    class Sim:
        n = 0

        def render(self):
            self.n += 1
            return Frame(np.full((4, 4, 3), self.n, np.uint8))

    class DropEvenFrames:
        k = 0

        def reset(self, seed):
            self.k = 0

        def apply(self, frame):
            self.k += 1
            return None if self.k % 2 == 0 else frame

    class Detector:
        def restart(self):  # a detector keeps no sequence
            pass

    loop = Loop(Sim(), Detector(), None, None, perturbation=DropEvenFrames())
    loop.begin(0)
    seen = [int(loop.camera().image[0, 0, 0]) for _ in range(5)]
    assert seen == [1, 1, 3, 3, 5]


@pytest.mark.parametrize(
    ("setting", "message"),
    [
        ({"occlusion": 1.5}, "perturbation.occlusion: 1.5; allowed"),
        ({"noise_sigma": -1.0}, "perturbation.noise_sigma: -1; allowed"),
        ({"drop": float("nan")}, "perturbation.drop: nan; allowed"),
    ],
)
def test_bad_perturbation_settings_are_one_line(setting, message):
    with pytest.raises(ConfigError, match=message.replace("(", r"\(")):
        ImageConfig(**setting).check()


def test_a_perturbed_camera_still_arrives_and_the_result_says_how(run_task):
    result, _ = run_task(
        [
            "+experiment=sphere_local",
            "perturbation=image",
            "perturbation.occlusion=0.3",
            "perturbation.noise_sigma=5",
            "recording.enabled=false",
        ]
    )
    assert result["status"] == "converged", result["reason"]
    assert result["perturbation"]["occlusion"] == 0.3
    assert result["perturbation"]["noise_sigma"] == 5
