"""Control criteria c(I): the quality of a matched feature set (paper, section III-A, eq. 4-9).

c(I) = (C_n, E_u, E_v, |u_bar|, |v_bar|, sigma_u, sigma_v) describes the current image's
matched features: how many (eq. 5), how evenly spread (entropies, eq. 6-7), how far their
centroid sits from the principal point (eq. 8) and how wide they spread (eq. 9). Positions are
measured in image widths and heights from the principal point, so every criterion lies in
[0, 1] whatever the resolution.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from framework.types import Intrinsics, MatchedSet

NAMES = ("C_n", "E_u", "E_v", "u_bar", "v_bar", "sigma_u", "sigma_v")


@dataclass
class CriteriaSettings:
    """Control criteria c(I) (eq. 5-9; the config's ``criteria`` group: this class is its
    schema)."""

    #: fewest matches that count (C_n = 0 below; also the graph's edge threshold)
    n_min: int = 5
    n_max: int = 40
    #: columns and rows of the entropy histograms
    bins: int = 10


def normalised_error(f: np.ndarray, ranges: np.ndarray) -> np.ndarray:
    """|f_i| / range_i: each component of f(I) in [0, 1] by its maximum range (section III-A),
    the range taken from the training data."""
    return np.abs(np.asarray(f, dtype=float)) / np.asarray(ranges, dtype=float)


def total_error(f_normalised: np.ndarray) -> np.ndarray:
    """f_hat (eq. 4): the sum of the normalised feature errors (last axis)."""
    return np.abs(np.asarray(f_normalised)).sum(axis=-1)


def count_criterion(n: int, n_min: int, n_max: int = 40) -> float:
    """C_n (eq. 5): 0 below n_min, n / n_max in between, saturating at 1 from n_max on."""
    if n < n_min:
        return 0.0
    return min(1.0, n / n_max)


def entropy(values: np.ndarray, low: float, high: float, bins: int = 10) -> float:
    """E_u or E_v (eq. 6-7): entropy of the feature histogram over ``bins`` equal columns (rows)
    of the image, logarithm base ``bins``: 1 for a uniform spread, 0 when all features share
    one column."""
    n = len(values)
    if n == 0:
        return 0.0
    # np.histogram's bins (edges from linspace, the last closed), without its generality:
    # this runs for every edge of the view graph
    edges = _edges(float(low), float(high), int(bins))
    column = np.searchsorted(edges, np.clip(values, low, high), side="right") - 1
    counts = np.bincount(np.minimum(column, bins - 1), minlength=bins)
    h = counts[counts > 0] / n
    return float(-(h * np.log(h)).sum() / np.log(bins))


@lru_cache(maxsize=64)
def _edges(low: float, high: float, bins: int) -> np.ndarray:
    edges = np.linspace(low, high, bins + 1)
    edges.setflags(write=False)
    return edges


def centroid_offset(values: np.ndarray) -> float:
    """|u_bar| or |v_bar| (eq. 8): distance of the feature centroid from the principal point.

    The printed formula puts the absolute value inside the sum; the text (and the name) speak of
    the centroid's deviation from the origin, which is what this computes: |mean(u - u0)|.
    The spread is captured separately by eq. 9.
    """
    return float(abs(np.mean(values))) if len(values) else 0.0


def variance(values: np.ndarray) -> float:
    """sigma_u or sigma_v (eq. 9): variance of the positions about their mean."""
    return float(np.var(values)) if len(values) else 0.0


def control_criteria(
    matched: MatchedSet, intrinsics: Intrinsics, settings: CriteriaSettings
) -> np.ndarray:
    """c(I) of the current image's matched features, ordered as :data:`NAMES`."""
    K = intrinsics
    # normalised coordinates -> image widths / heights from the principal point
    u = matched.positions[:, 0] * K.fx / K.width
    v = matched.positions[:, 1] * K.fy / K.height
    u_low, u_high = -K.cx / K.width, (K.width - K.cx) / K.width
    v_low, v_high = -K.cy / K.height, (K.height - K.cy) / K.height
    return np.array(
        [
            count_criterion(len(matched), settings.n_min, settings.n_max),
            entropy(u, u_low, u_high, settings.bins),
            entropy(v, v_low, v_high, settings.bins),
            centroid_offset(u),
            centroid_offset(v),
            variance(u),
            variance(v),
        ]
    )
