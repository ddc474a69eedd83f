"""Control criteria c(I) (eq. 4-9) on constructed feature sets."""

from __future__ import annotations

import numpy as np
import pytest

from framework.criteria import (
    CriteriaSettings,
    centroid_offset,
    control_criteria,
    count_criterion,
    entropy,
    normalised_error,
    total_error,
    variance,
)
from framework.types import Intrinsics, MatchedSet

K = Intrinsics(320, 240, 300.0, 300.0, 159.5, 119.5)


def matched_at(pixels: np.ndarray) -> MatchedSet:
    xy = K.normalise(pixels)
    n = len(xy)
    z = np.zeros(n)
    return MatchedSet(xy, z, z + 0.01, xy, z, z + 0.01, np.arange(n))


def test_total_error_is_the_sum_of_range_normalised_errors():
    f = np.array([[0.1, -0.2, 0.0, 0.05, -0.05, 0.3]])
    ranges = np.array([0.2, 0.4, 0.1, 0.1, 0.1, 0.6])
    fn = normalised_error(f, ranges)
    np.testing.assert_allclose(fn, [[0.5, 0.5, 0.0, 0.5, 0.5, 0.5]])
    assert total_error(fn)[0] == pytest.approx(2.5)


@pytest.mark.parametrize(
    ("n", "expected"), [(3, 0.0), (4, 0.0), (5, 5 / 40), (20, 0.5), (40, 1.0), (90, 1.0)]
)
def test_count_criterion_needs_n_min_and_saturates_at_n_max(n, expected):
    assert count_criterion(n, n_min=5, n_max=40) == pytest.approx(expected)


def test_uniform_spread_has_entropy_near_one_and_one_cell_zero():
    rng = np.random.default_rng(0)
    assert entropy(rng.uniform(0, 1, 5000), 0.0, 1.0, 10) > 0.99
    assert entropy(np.full(50, 0.42), 0.0, 1.0, 10) == 0.0
    # two equally filled columns of ten: log_10(2)
    assert entropy(np.r_[np.full(20, 0.05), np.full(20, 0.95)], 0, 1, 10) == pytest.approx(
        np.log(2) / np.log(10)
    )


def test_shifted_set_raises_the_centroid_offset_but_not_the_variance():
    rng = np.random.default_rng(1)
    u = rng.normal(0, 0.1, 200)
    assert centroid_offset(u) < 0.02
    assert centroid_offset(u + 0.3) == pytest.approx(centroid_offset(u) + 0.3, abs=0.02)
    assert variance(u + 0.3) == pytest.approx(variance(u))


def test_criteria_of_a_well_spread_set_and_of_a_clustered_corner():
    rng = np.random.default_rng(2)
    spread = matched_at(np.column_stack((rng.uniform(0, 320, 400), rng.uniform(0, 240, 400))))
    corner = matched_at(np.column_stack((rng.uniform(0, 40, 12), rng.uniform(0, 30, 12))))
    s = CriteriaSettings(n_min=5, n_max=40, bins=10)
    c_spread, c_corner = control_criteria(spread, K, s), control_criteria(corner, K, s)
    C_n, E_u, E_v, u_bar, v_bar, s_u, s_v = range(7)
    assert c_spread[C_n] == 1.0 and c_corner[C_n] == pytest.approx(12 / 40)
    assert c_spread[E_u] > 0.95 and c_spread[E_v] > 0.95
    assert c_corner[E_u] < 0.35 and c_corner[E_v] < 0.35
    assert c_spread[u_bar] < 0.05 and c_corner[u_bar] > 0.4  # image widths
    assert c_spread[s_u] == pytest.approx(1 / 12, rel=0.15)  # variance of a uniform on [0, 1]
    assert c_corner[s_u] < 0.01 and c_corner[s_v] < 0.01
    assert np.all((c_spread >= 0) & (c_spread <= 1)) and np.all((c_corner >= 0) & (c_corner <= 1))


def test_criteria_do_not_depend_on_image_resolution():
    rng = np.random.default_rng(3)
    px = np.column_stack((rng.uniform(0, 320, 80), rng.uniform(0, 240, 80)))
    big = Intrinsics(640, 480, 600.0, 600.0, 319.5, 239.5)
    xy = K.normalise(px)
    m_big = MatchedSet(
        xy, np.zeros(80), np.zeros(80), xy, np.zeros(80), np.zeros(80), np.arange(80)
    )
    s = CriteriaSettings()
    np.testing.assert_allclose(
        control_criteria(matched_at(px), K, s), control_criteria(m_big, big, s), atol=0.02
    )


def test_entropy_bins_are_numpys_histogram_bins_edges_included():
    rng = np.random.default_rng(0)
    for bins in (2, 3, 10, 17):
        low, high = -0.5, 0.5 + 1e-3
        edges = np.linspace(low, high, bins + 1)
        for values in (
            rng.uniform(low - 0.2, high + 0.2, 40),  # clipped at both ends
            edges[rng.integers(0, bins + 1, 40)],  # on the edges, the last one closed
        ):
            counts, _ = np.histogram(np.clip(values, low, high), bins=bins, range=(low, high))
            h = counts[counts > 0] / len(values)
            assert entropy(values, low, high, bins) == -(h * np.log(h)).sum() / np.log(bins)
