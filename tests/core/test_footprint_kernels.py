"""The compiled footprint loops (stack.core.footprint_kernels) against the array forms of the same geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.core.footprint import body_polygons, car_polygon, disc_cover, trailer_polygon
from stack.core.kinematics import state_from_trailer
from stack.core.vehicle import VehicleParams

RIGS = [VehicleParams(), VehicleParams(hitch_offset=0.9, trailer_wheelbase=3.5)]


def _states(rng, n: int, p: VehicleParams) -> np.ndarray:
    return np.stack([state_from_trailer(rng.uniform(-20, 20), rng.uniform(-20, 20), rng.uniform(-math.pi, math.pi),
                                        rng.uniform(-1.0, 1.0), p) for _ in range(n)])


@pytest.mark.parametrize("p", RIGS)
def test_body_polygons_are_the_car_and_trailer_rectangles(p):
    x = _states(np.random.default_rng(1), 300, p).reshape(3, 100, 4)  # leading axes kept
    expected = np.stack((car_polygon(x, p), trailer_polygon(x, p)), axis=-3)
    np.testing.assert_allclose(body_polygons(x, p), expected, rtol=0.0, atol=1e-12)
    assert body_polygons(x[0, 0], p).shape == (2, 4, 2)


@pytest.mark.parametrize("p", RIGS)
def test_disc_centres_are_those_of_the_namespace_form(p):
    cover = disc_cover(p, 5, 3)
    x = _states(np.random.default_rng(2), 200, p).reshape(2, 100, 4)
    xs, ys = cover.centres_xy(x[..., 0], x[..., 1], x[..., 2], x[..., 3], p)
    expected = np.stack((np.stack(xs, axis=-1), np.stack(ys, axis=-1)), axis=-1)
    np.testing.assert_allclose(cover.centres(x, p), expected, rtol=0.0, atol=1e-12)
    assert cover.centres(np.zeros((0, 4)), p).shape == (0, cover.count, 2)
