"""The world and the exact FootprintChecker, and where the paper's centre-line test falls short of it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.core.footprint import body_polygons, car_polygon, centreline_points, self_overlap, trailer_polygon
from stack.core.geometry import box_polygon
from stack.core.grid import centreline_collides, inflate, rasterise
from stack.core.kinematics import state_from_trailer
from stack.core.vehicle import VehicleParams
from stack.core.world import FootprintChecker, World

P = VehicleParams()


def _cluttered_world() -> World:
    obstacles = [
        box_polygon(0.0, 0.0, 4.0, 2.0, 0.3),
        box_polygon(-8.0, 5.0, 1.0, 6.0, 0.0),
        box_polygon(7.0, -6.0, 3.0, 3.0, 1.0),
        [[5.0, 5.0], [9.0, 6.0], [6.0, 9.0]],                                         # triangle
        [[-6.0 + math.cos(a), -5.0 + math.sin(a)] for a in np.arange(5) * 2 * math.pi / 5],  # pentagon
    ]
    return World.build((-15.0, -12.0, 15.0, 12.0), obstacles, 0.1)


def _random_states(rng, n):
    xt = rng.uniform(-14.0, 14.0, n)
    yt = rng.uniform(-11.0, 11.0, n)
    yaw = rng.uniform(-math.pi, math.pi, n)
    hitch = rng.uniform(-1.0, 1.0, n)
    return np.stack([state_from_trailer(*v, P) for v in zip(xt, yt, yaw, hitch)])


def test_build_normalises_vertex_order_and_freezes():
    w = World.build((0, 0, 10, 10), [[[1, 1], [1, 2], [2, 2], [2, 1]]])  # clockwise in
    poly = w.obstacles[0]
    area = 0.5 * np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1])
    assert area > 0
    with pytest.raises(ValueError):
        poly[0, 0] = 5.0


def test_body_polygons_have_the_declared_dimensions():
    x = state_from_trailer(0.0, 0.0, 0.0, 0.0, P)
    car, tr = car_polygon(x, P), trailer_polygon(x, P)
    np.testing.assert_allclose(car.min(axis=0), [x[0] - P.rear_overhang, -P.width / 2], atol=1e-12)
    np.testing.assert_allclose(car.max(axis=0), [x[0] + P.wheelbase + P.front_overhang, P.width / 2], atol=1e-12)
    np.testing.assert_allclose(tr.min(axis=0), [-P.trailer_rear, -P.trailer_width / 2], atol=1e-12)
    np.testing.assert_allclose(tr.max(axis=0), [P.trailer_front, P.trailer_width / 2], atol=1e-12)
    assert body_polygons(x, P).shape == (2, 4, 2)
    assert not self_overlap(x, P)
    assert self_overlap(state_from_trailer(0.0, 0.0, 0.0, math.radians(150), P), P)  # folded: bodies meet


def test_clearance_is_exact_on_a_known_configuration():
    # Straight rig along x, trailer axle at the origin; a wall 0.7 m beside the trailer's left side and the map
    # edge 0.4 m beyond the car's front bumper.
    x = state_from_trailer(0.0, 0.0, 0.0, 0.0, P)
    front = x[0] + P.wheelbase + P.front_overhang
    wall = box_polygon(0.0, P.trailer_width / 2 + 0.7 + 0.5, 2.0, 1.0, 0.0)
    checker = FootprintChecker.build(World.build((-10, -10, 20, 10), [wall]), P)
    assert float(checker.clearance(x)) == pytest.approx(0.7, abs=1e-12)
    checker = FootprintChecker.build(World.build((-10, -10, front + 0.4, 10), [wall]), P)
    assert float(checker.clearance(x)) == pytest.approx(0.4, abs=1e-12)
    # Pushed 0.25 m into the wall: the penetration depth, negative.
    checker = FootprintChecker.build(World.build((-10, -10, 20, 10), [wall]), P)
    assert float(checker.clearance(state_from_trailer(0.0, 0.95, 0.0, 0.0, P))) == pytest.approx(-0.25, abs=1e-12)


@pytest.mark.parametrize("margin", [0.0, 0.3])
def test_collides_agrees_with_exact_clearance_on_random_poses(margin):
    checker = FootprintChecker.build(_cluttered_world(), P)
    x = _random_states(np.random.default_rng(20 + int(margin * 10)), 1500)
    clear = checker.clearance(x)
    hit = checker.collides(x, margin=margin)
    decided = np.abs(clear - margin) > 1e-9  # ties at exactly the margin may go either way
    np.testing.assert_array_equal(hit[decided], (clear < margin)[decided])
    # Both outcomes are well represented, so the agreement means something.
    assert 0.2 < hit.mean() < 0.8
    # Scalar states work too.
    assert bool(checker.collides(x[0], margin)) == bool(hit[0])


def test_the_compiled_clearance_is_the_array_geometrys_signed_distance_on_random_poses():
    from stack.core.geometry import signed_distance
    from stack.core.world import bounds_clearance

    world = _cluttered_world()
    checker = FootprintChecker.build(world, P)
    x = _random_states(np.random.default_rng(31), 400)
    polys = body_polygons(x, P)  # [400, 2, 4, 2]
    expected = bounds_clearance(polys, world.bounds)
    for o in world.obstacles:
        expected = np.minimum(expected, signed_distance(polys, o[None]))
    np.testing.assert_allclose(checker.polygon_clearance(polys), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(checker.clearance(x), expected.min(axis=-1), rtol=0, atol=1e-12)
    assert (expected < 0).any() and (expected > 0).any()  # overlaps and gaps both tested
    assert checker.clearance(x[0]).shape == ()  # one state: a number


def test_collides_handles_a_world_without_obstacles():
    checker = FootprintChecker.build(World.build((-20, -20, 20, 20), []), P)
    x = np.stack([state_from_trailer(0, 0, 0, 0, P), state_from_trailer(19.5, 0, 0, 0, P)])
    assert checker.collides(x).tolist() == [False, True]  # the map edge is an obstacle
    assert checker.clearance(x)[1] < 0.0 < checker.clearance(x)[0]


# --- the paper's centre-line test against the exact footprint ------------------------------------------------

def _paper_test(world: World, x: np.ndarray) -> bool:
    inflated = inflate(rasterise(world), P.inflation_radius)
    return bool(centreline_collides(inflated, centreline_points(x, P, 0.05)))


def test_centreline_test_misses_a_post_thinner_than_a_cell():
    # A 3 cm post between cell centres (they lie at 0.05 + 0.1 k): no cell centre falls in it, so the binary map
    # has no occupied cell and no inflation, yet the post stands inside the trailer body.
    post = [[1.01, 0.41], [1.04, 0.41], [1.04, 0.44], [1.01, 0.44]]
    world = World.build((-20.0, -20.0, 20.0, 20.0), [post])
    assert not rasterise(world).occupied.any()
    x = state_from_trailer(0.5, 0.0, 0.0, 0.0, P)  # trailer body spans x in [-0.5, 2.5], y in [-1, 1]
    assert not _paper_test(world, x)
    checker = FootprintChecker.build(world, P)
    assert bool(checker.collides(x))
    assert float(checker.clearance(x)) < 0.0


def test_centreline_test_misses_an_overlap_smaller_than_half_a_cell():
    # A kerb whose top edge (y = 1.04) lies just below the row of cell centres at y = 1.05: the occupied cells
    # end at the centre y = 0.95, inflation by 1.0 m reaches at most the cell centred at 1.95, and the trailer's
    # centre line at y = 2.02 sits in the free cell centred at 2.05. Its 1.0 m half width still reaches y = 1.02.
    kerb = box_polygon(0.0, 0.52, 1.0, 1.04, 0.0)
    world = World.build((-20.0, -20.0, 20.0, 20.0), [kerb])
    x = state_from_trailer(0.0, 2.02, 0.0, 0.0, P)
    assert not _paper_test(world, x)
    checker = FootprintChecker.build(world, P)
    assert bool(checker.collides(x))
    assert float(checker.clearance(x)) == pytest.approx(-0.02, abs=1e-12)


def test_centreline_test_catches_what_it_is_designed_for():
    # The same kerb 0.3 m higher: now cell centres fall inside and the inflated map covers the centre line.
    kerb = box_polygon(0.0, 0.82, 1.0, 1.64, 0.0)
    world = World.build((-20.0, -20.0, 20.0, 20.0), [kerb])
    x = state_from_trailer(0.0, 2.02, 0.0, 0.0, P)
    assert _paper_test(world, x)
    assert bool(FootprintChecker.build(world, P).collides(x))
