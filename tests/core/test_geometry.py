"""Exact convex-polygon geometry: signed distance, separation, convexity, containment."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from stack.core.geometry import (
    box_polygon,
    counter_clockwise,
    is_convex,
    points_in_convex,
    rectangles,
    separation,
    signed_area,
    signed_distance,
)


def square(x0, y0, side=1.0):
    return np.array([[x0, y0], [x0 + side, y0], [x0 + side, y0 + side], [x0, y0 + side]], dtype=float)


@pytest.mark.parametrize("a, b, expected", [
    (square(0, 0), square(1.5, 0), 0.5),                              # side by side, gap 0.5
    (square(0, 0), square(2, 2), math.sqrt(2.0)),                     # corner to corner
    (square(0, 0), square(1, 0.3), 0.0),                              # touching along an edge
    (square(0, 0, 2), square(1, 0, 2), -1.0),                         # overlapping by 1 along x
    (square(0, 0, 2), square(0.5, 1.8, 1), -0.2),                     # shallow overlap from above
    (square(0, 0, 4), square(1, 1, 1), -2.0),                         # contained: shortest exit is 2 to the left/down
    (box_polygon(0, 3, 2, 2, math.pi / 4), square(-1, 0, 2), 3 - math.sqrt(2) - 2),  # diamond tip above an edge
])
def test_signed_distance_on_known_configurations(a, b, expected):
    assert float(signed_distance(a, b)) == pytest.approx(expected, abs=1e-12)
    assert float(signed_distance(b, a)) == pytest.approx(expected, abs=1e-12)


def test_signed_distance_is_invariant_under_rigid_motion():
    rng = np.random.default_rng(10)
    a = box_polygon(0.0, 0.0, 3.0, 1.0, 0.3)
    b = box_polygon(2.5, 1.5, 1.0, 2.0, -0.7)
    d0 = float(signed_distance(a, b))
    for _ in range(10):
        th, t = rng.uniform(-math.pi, math.pi), rng.uniform(-50, 50, 2)
        rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
        assert float(signed_distance(a @ rot.T + t, b @ rot.T + t)) == pytest.approx(d0, abs=1e-10)


def _boundary_samples(poly, n=400):
    nxt = np.roll(poly, -1, axis=0)
    s = np.linspace(0.0, 1.0, n, endpoint=False)[:, None, None]
    return (poly + s * (nxt - poly)).reshape(-1, 2)


def test_signed_distance_matches_dense_boundary_sampling_when_separated():
    # An independent estimate: the closest pair of densely sampled boundary points is at least the exact distance
    # and exceeds it by no more than the sampling step.
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(40):
        a = box_polygon(*rng.uniform(-3, 3, 2), *rng.uniform(0.5, 3, 2), rng.uniform(-math.pi, math.pi))
        b = box_polygon(*rng.uniform(-3, 3, 2), *rng.uniform(0.5, 3, 2), rng.uniform(-math.pi, math.pi))
        d = float(signed_distance(a, b))
        if d <= 0.0:
            continue
        pa, pb = _boundary_samples(a), _boundary_samples(b)
        brute = float(cKDTree(pb).query(pa)[0].min())
        step = 3.0 / 400
        assert d - 1e-12 <= brute <= d + step
        checked += 1
    assert checked >= 10


def test_separation_is_a_lower_bound_and_exact_when_overlapping():
    rng = np.random.default_rng(12)
    for _ in range(100):
        a = box_polygon(*rng.uniform(-2, 2, 2), *rng.uniform(0.5, 3, 2), rng.uniform(-math.pi, math.pi))
        b = box_polygon(*rng.uniform(-2, 2, 2), *rng.uniform(0.5, 3, 2), rng.uniform(-math.pi, math.pi))
        sep, d = float(separation(a, b)), float(signed_distance(a, b))
        assert sep <= d + 1e-12
        if sep <= 0:
            assert sep == d


def test_signed_distance_broadcasts():
    a = np.stack([square(0, 0), square(5, 0)])          # [2, 4, 2]
    b = np.stack([square(2, 0), square(0, 3), square(0, 0.5)])  # [3, 4, 2]
    d = signed_distance(a[:, None], b[None, :])
    assert d.shape == (2, 3)
    assert d[0, 0] == pytest.approx(1.0) and d[1, 0] == pytest.approx(2.0)
    assert d[0, 1] == pytest.approx(2.0) and d[0, 2] == pytest.approx(-0.5)


def test_rectangles_span_ahead_and_behind_the_reference_point():
    r = rectangles(1.0, 2.0, math.pi / 2, 3.0, 1.0, 0.5)
    np.testing.assert_allclose(r.min(axis=0), [0.5, 1.0], atol=1e-12)
    np.testing.assert_allclose(r.max(axis=0), [1.5, 5.0], atol=1e-12)
    assert signed_area(r) == pytest.approx(4.0)  # counter-clockwise, 4 x 1


@pytest.mark.parametrize("poly, convex", [
    (square(0, 0), True),
    (square(0, 0)[::-1], True),                                           # clockwise is fine
    ([[0, 0], [2, 0], [1, 1]], True),
    ([[0, 0], [2, 0], [2, 2], [1, 0.5], [0, 2]], False),                  # concave notch
    ([[0, 0], [1, 0], [1, 0], [0, 1]], False),                            # repeated vertex
    ([[math.cos(a), math.sin(a)] for a in np.arange(5) * 4 * math.pi / 5], False),  # pentagram
])
def test_is_convex(poly, convex):
    assert is_convex(np.asarray(poly, dtype=float)) is convex


def test_counter_clockwise_and_point_containment():
    cw = square(0, 0, 2)[::-1]
    ccw = counter_clockwise(cw)
    assert signed_area(ccw) == pytest.approx(4.0)
    pts = np.array([[1, 1], [0, 0], [2.01, 1], [-0.01, 1], [1, 1.999]])
    assert points_in_convex(pts, ccw).tolist() == [True, True, False, False, True]
