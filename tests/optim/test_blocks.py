"""The vectorised clearance blocks (stack.optim.blocks) give the numbers of the per-piece formulation they replace."""

from __future__ import annotations

import numpy as np
import pytest

from stack.core.footprint import disc_cover
from stack.core.geometry import box_polygon
from stack.core.grid import DistanceField, distance_field, rasterise
from stack.core.vehicle import VehicleParams
from stack.core.world import World
from stack.optim.blocks import (affine_clearance, body_soft_min_and_min_np, body_soft_min_np, field_values,
                                linearise_clearance, linearise_disc_clearance)

P = VehicleParams()


@pytest.fixture(scope="module")
def field() -> DistanceField:
    boxes = [box_polygon(-3.0, -3.5, 6.0, 2.0, 0.3), box_polygon(5.0, 3.0, 3.0, 1.5, 0.0)]
    world = World.build((-12, -6, 12, 6), boxes, 0.1)
    return distance_field(rasterise(world))


@pytest.mark.parametrize("shape", [(90, 440), (1, 5), (5, 1), (2, 2), (1, 1)])
def test_field_values_equal_the_fields_own_lookup_everywhere_off_the_map_and_at_non_finite_points(shape):
    rng = np.random.default_rng(3)
    ny, nx = shape
    field = DistanceField((-3.0, 1.0), 0.1, rng.normal(size=shape))
    inside = np.stack((rng.uniform(-3.2, -2.8 + 0.1 * nx, 5000), rng.uniform(0.8, 1.2 + 0.1 * ny, 5000)), axis=-1)
    centres = np.stack(np.meshgrid(-3 + 0.1 * (np.arange(nx) + 0.5), 1 + 0.1 * (np.arange(ny) + 0.5)),
                       axis=-1).reshape(-1, 2)
    edges = np.array([[-3.0, 1.0], [-3 + 0.1 * nx, 1 + 0.1 * ny], [-3.0 - 1e-9, 1.05], [np.nan, 1.0],
                      [np.inf, 1.0], [-np.inf, -np.inf], [50.0, 50.0]])
    points = np.concatenate((inside, centres, edges))
    got = field_values(field, points)
    assert np.all(np.isfinite(got))
    np.testing.assert_allclose(got, field.at(points), rtol=0, atol=1e-12)
    # Any leading shape.
    np.testing.assert_allclose(field_values(field, inside.reshape(50, 100, 2)), field.at(inside.reshape(50, 100, 2)),
                               rtol=0, atol=1e-12)


def test_body_soft_min_and_min_equal_the_per_body_soft_min_and_the_per_body_minimum():
    rng = np.random.default_rng(5)
    gaps = rng.normal(0.3, 0.5, size=(2, 30, 14))
    soft, low = body_soft_min_and_min_np(gaps, 8, 40.0)
    np.testing.assert_allclose(soft, body_soft_min_np(gaps, 8, 40.0), rtol=0, atol=1e-13)
    np.testing.assert_array_equal(low, np.stack((gaps[..., :8].min(-1), gaps[..., 8:].min(-1)), axis=-1))
    # Large gaps would overflow an unshifted soft-min; the shifted one stays finite.
    soft, _ = body_soft_min_and_min_np(gaps + 100.0, 8, 40.0)
    np.testing.assert_allclose(soft, body_soft_min_np(gaps + 100.0, 8, 40.0), rtol=0, atol=1e-12)


def test_linearised_disc_clearance_equals_the_models_and_gaps_of_each_disc_taken_one_lookup_at_a_time(field):
    rng = np.random.default_rng(7)
    cover = disc_cover(P, 8, 6)
    x = rng.uniform([-9, -4, -np.pi, -np.pi], [9, 4, np.pi, np.pi], size=(30, 4))
    x[:, 3] = x[:, 2] - rng.uniform(-0.8, 0.8, 30)
    x[0, :2] = [11.9, 5.9]  # discs off the map and on its edge cells take the edge rules of the lookup
    other = x + rng.normal(0, 0.2, size=x.shape)
    margin = 0.05
    models, gap, other_gap = linearise_disc_clearance(field, cover, P, x, other, margin)
    centres = cover.centres(x, P)
    want = linearise_clearance(field, centres)
    assert models.shape == want.shape == (30, cover.count, 3)
    np.testing.assert_allclose(models, want, rtol=0, atol=1e-11)
    np.testing.assert_allclose(gap, affine_clearance(want, centres) - cover.radii - margin, rtol=0, atol=1e-11)
    np.testing.assert_allclose(other_gap, field.at(cover.centres(other, P)) - cover.radii - margin, rtol=0,
                               atol=1e-12)
    # Leading shapes are kept, and the second set may have its own.
    m2, g2, o2 = linearise_disc_clearance(field, cover, P, x.reshape(5, 6, 4), other[:7], margin)
    assert m2.shape == (5, 6, cover.count, 3) and g2.shape == (5, 6, cover.count) and o2.shape == (7, cover.count)
    np.testing.assert_allclose(m2.reshape(models.shape), models, rtol=0, atol=0)
    np.testing.assert_allclose(o2, other_gap[:7], rtol=0, atol=0)
