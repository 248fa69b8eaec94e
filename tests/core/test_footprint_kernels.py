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


@pytest.mark.parametrize("p", RIGS, ids=["default", "long"])
def test_the_point_gap_loop_is_the_array_forms_point_gap_less_the_reach(p):
    from stack.core.footprint import POINT_GAP_SMOOTHING, body_extents, body_point_gaps
    from stack.core.footprint_kernels import point_gaps_into

    rng = np.random.default_rng(8)
    x = _states(rng, 20, p)
    discs = np.concatenate((x[:, None, :2] + rng.uniform(-8, 8, (20, 5, 2)), rng.uniform(0, 2, (20, 5, 1))), axis=2)
    out = np.empty((20, 2, 5))
    point_gaps_into(x, discs, p.hitch_offset, p.trailer_wheelbase, np.stack(body_extents(p)), POINT_GAP_SMOOTHING,
                    out)
    s = x[:, None, :]
    car, trailer = body_point_gaps(s[..., 0], s[..., 1], s[..., 2], s[..., 3], discs[..., 0], discs[..., 1], p)
    np.testing.assert_allclose(out[:, 0], car - discs[..., 2], rtol=0, atol=1e-12)
    np.testing.assert_allclose(out[:, 1], trailer - discs[..., 2], rtol=0, atol=1e-12)
    assert (out < 0).any() and (out > 0).any()  # points inside and outside the bodies
