"""A deterministic panorama for the semi-cylinder scene (paper, section IV-B, Fig. 7).

The paper textures the inside of its semi-cylinder with a panoramic photo of the campus: a band
of buildings and trees between sky and ground, with one stretch "which mostly contains sky and
ground and therefore few distinctive features". This module builds a stand-in from the real
photographs and textures that scikit-image ships inside its wheel (read from the installed
package, never downloaded): a band of photographs and textures (astronaut, coffee, chelsea,
rocket, motorcycle, camera, coins, grass, gravel; each used once where the band is not
wider than all of them side by side, since a repeated patch would match between views far
apart), between a smooth sky and smooth ground. The band has a wavy skyline and, centred
about 30% of the way across (left to right), a stretch where it thins to a narrow strip:
there the upper and lower reference views see mostly sky or ground, the middle rows a thin
line of scenery.

The same ``seed`` and size give the same image, byte for byte (the order and crops of the
photographs and the skyline come from the seed); the PNG is cached under
``<cache_dir>/textures/``.
"""

from __future__ import annotations

import importlib.resources
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np

from framework.cache import Cache, digest, read_image, write_image

#: Bumped whenever the construction changes (it is part of the cache key).
VERSION = 2

#: Photographs and textures (colour or grey) of the band, all bundled in the scikit-image
#: wheel. Not ``brick.png``: a periodic pattern matches itself shifted by a period.
PHOTOS = (
    "astronaut.png",
    "coffee.png",
    "chelsea.png",
    "rocket.jpg",
    "motorcycle_left.png",
    "camera.png",
    "coins.png",
    "grass.png",
    "gravel.png",
)


@dataclass(frozen=True)
class PanoramaSpec:
    """Layout of the panorama, as fractions of its width (across) and height (up)."""

    width: int = 2700
    height: int = 600
    seed: int = 0
    #: Height of the band of scenery where it is full, and in the thinned stretch.
    band: float = 0.70
    thin_band: float = 0.12
    #: Centre and width of the thinned stretch (flat part), and of each taper beside it.
    thin_centre: float = 0.30
    thin_width: float = 0.10
    taper: float = 0.05


def skimage_image(name: str) -> np.ndarray:
    """An RGB uint8 image from scikit-image's bundled data directory (no network)."""
    path = Path(str(importlib.resources.files("skimage.data") / name))
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)  # grey files come back as 3 equal channels
    if image is None:
        raise FileNotFoundError(f"scikit-image data file '{name}' is not in the installed wheel")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def _tint(image: np.ndarray, colour: np.ndarray) -> np.ndarray:
    """A grey image coloured by multiplying with ``colour`` (RGB in 0..1)."""
    grey = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY).astype(np.float32)
    return np.clip(grey[..., None] * colour[None, None, :], 0, 255).astype(np.uint8)


def _is_grey(image: np.ndarray) -> bool:
    return bool(np.all(image[..., 0] == image[..., 1]) and np.all(image[..., 1] == image[..., 2]))


def _smooth_profile(rng: np.random.Generator, n: int, amplitude: float) -> np.ndarray:
    """A smooth random curve of n samples in [-amplitude, amplitude] (a few sinusoids)."""
    x = np.linspace(0.0, 1.0, n)
    y = np.zeros(n)
    for k in (3, 7, 13, 29):
        y += rng.uniform(0.4, 1.0) / np.sqrt(k) * np.sin(2 * np.pi * (k * x + rng.uniform()))
    return amplitude * y / np.max(np.abs(y))


def _band_row(rng: np.random.Generator, spec: PanoramaSpec, band_px: int) -> np.ndarray:
    """The photographs side by side at the band's height, cross-faded, in a seeded order and
    with seeded crops, exactly ``spec.width`` wide."""
    fade = 24
    tiles: list[np.ndarray] = []
    # Every photograph once, in a seeded order; again (in another order, other crops) only
    # while they do not cover the band (a panorama much wider than its height).
    while not tiles or sum(t.shape[1] - fade for t in tiles) < spec.width + fade:
        for name in rng.permutation(PHOTOS):
            img = skimage_image(str(name))
            if _is_grey(img):
                img = _tint(img, rng.uniform(0.75, 1.05, size=3).astype(np.float32))
            h, w = img.shape[:2]
            size = (round(w * band_px / h), band_px)
            tile = cv2.resize(img, size, interpolation=cv2.INTER_AREA)
            keep = int(tile.shape[1] * rng.uniform(0.6, 0.9))  # a seeded crop of each
            x0 = int(rng.integers(0, tile.shape[1] - keep + 1))
            tiles.append(tile[:, x0 : x0 + keep].astype(np.float32))
    row = tiles[0]
    for tile in tiles[1:]:
        a = np.linspace(0.0, 1.0, fade, dtype=np.float32)[None, :, None]
        seam = row[:, -fade:] * (1.0 - a) + tile[:, :fade] * a
        row = np.concatenate([row[:, :-fade], seam, tile[:, fade:]], axis=1)
    if row.shape[1] < spec.width:
        raise ValueError(f"panorama: photographs cover {row.shape[1]} px, need {spec.width}")
    x0 = int(rng.integers(0, row.shape[1] - spec.width + 1))
    return row[:, x0 : x0 + spec.width]


def _thickness(spec: PanoramaSpec) -> np.ndarray:
    """Half-height of the band (pixels) at every column: full, tapering down to the thin
    stretch and back up (raised-cosine tapers)."""
    u = (np.arange(spec.width) + 0.5) / spec.width
    full, thin = 0.5 * spec.band * spec.height, 0.5 * spec.thin_band * spec.height
    d = np.abs(u - spec.thin_centre) - 0.5 * spec.thin_width
    t = np.clip(d / spec.taper, 0.0, 1.0)  # 0 inside the thin stretch, 1 outside the tapers
    return thin + (full - thin) * 0.5 * (1.0 - np.cos(np.pi * t))


def build(spec: PanoramaSpec) -> np.ndarray:
    """The panorama, RGB uint8 (height, width, 3): deterministic in ``spec``."""
    rng = np.random.default_rng([VERSION, spec.seed])
    W, H = spec.width, spec.height
    band_px = round(spec.band * H)
    yy = np.arange(H, dtype=np.float32)[:, None]
    # Smooth sky (deep blue at the top to pale at the horizon) and ground (green-brown).
    h = yy / (H - 1)
    sky = np.array([70, 120, 200], np.float32) + h[..., None] * np.array([120, 100, 45], np.float32)
    ground = np.array([120, 110, 70], np.float32) - h[..., None] * np.array(
        [50, 45, 25], np.float32
    )
    sky = np.broadcast_to(sky, (H, W, 3))
    ground = np.broadcast_to(ground, (H, W, 3))
    # The band: photographs and textures side by side, none repeated (a repeated patch would
    # match between views far apart).
    band = _band_row(rng, spec, band_px)
    # Where each column of the band shows: centred on the horizon, with a wavy skyline.
    half = _thickness(spec)
    scale = half / (0.5 * spec.band * H)
    top = 0.5 * H - half + _smooth_profile(rng, W, 0.08 * H) * scale
    bottom = 0.5 * H + half + _smooth_profile(rng, W, 0.015 * H) * scale
    # Band rows are sampled so that its middle stays on the horizon when it thins.
    centre = 0.5 * H
    src_y = np.clip((yy - centre) + 0.5 * band_px, 0, band_px - 1).astype(np.int32)
    cols = np.arange(W)[None, :]
    scenery = band[src_y, np.broadcast_to(cols, (H, W))]
    # Antialiased edges (one-pixel ramps).
    alpha_top = np.clip(yy - top[None, :] + 0.5, 0.0, 1.0)
    alpha_bottom = np.clip(bottom[None, :] - yy + 0.5, 0.0, 1.0)
    background = np.where((yy < centre)[..., None], sky, ground)
    alpha = (alpha_top * alpha_bottom)[..., None]
    image = background * (1.0 - alpha) + scenery * alpha
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


def panorama_file(cache_dir: Path, spec: PanoramaSpec) -> Path:
    """The cached PNG of :func:`build` (built on first use, atomically)."""
    key = f"panorama-{digest(VERSION, asdict(spec))}"

    def write(tmp: Path) -> None:
        write_image(tmp, cv2.cvtColor(build(spec), cv2.COLOR_RGB2BGR))

    # built once under the cache's lock, checked by its checksum whenever it is used
    return Cache(cache_dir).get_or_build("textures", key, ".png", write, read_image)
