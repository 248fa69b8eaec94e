"""The bucketed obstacle index finds what a look at every obstacle finds: each corner's nearest obstacles and each
body's nearest vertices, within reach."""

from __future__ import annotations

import numpy as np

from stack.core.footprint import body_polygons
from stack.core.geometry import box_polygon
from stack.core.obstacle_index import ObstacleIndex
from stack.core.obstacle_kernels import polygon_distance, edge_table
from stack.core.vehicle import VehicleParams
from stack.core.world import World

P = VehicleParams()


def _world(seed: int) -> World:
    rng = np.random.default_rng(seed)
    boxes = [box_polygon(*rng.uniform(-9, 9, 2), *rng.uniform(0.3, 3.0, 2), rng.uniform(0, np.pi)) for _ in range(30)]
    tris = []
    for _ in range(10):
        c, ang = rng.uniform(-9, 9, 2), np.sort(rng.uniform(0, 2 * np.pi, 3))
        tris.append(c + 0.8 * np.column_stack((np.cos(ang), np.sin(ang))))
    return World.build((-12, -10, 12, 10), boxes + tris)


def _reference_distance(poly: np.ndarray, p: np.ndarray) -> float:
    """Signed distance by definition: the nearest of the edges as segments, negative when inside every edge."""
    a, b = poly, np.roll(poly, -1, axis=0)
    e = b - a
    t = np.clip(np.sum((p - a) * e, axis=1) / np.sum(e * e, axis=1), 0.0, 1.0)
    d = np.linalg.norm(p - a - t[:, None] * e, axis=1).min()
    inside = np.all(e[:, 0] * (p[1] - a[:, 1]) - e[:, 1] * (p[0] - a[:, 0]) > 0)
    return -d if inside else d


def test_polygon_distance_is_the_exact_signed_distance_with_its_gradient():
    world = _world(0)
    index = ObstacleIndex.build(world)
    pts = np.random.default_rng(1).uniform(-12, 12, (300, 2))
    for m in range(0, len(world.obstacles), 3):
        poly, n = index.polygons[m], int(index.counts[m])
        for p in pts:
            d, gx, gy = polygon_distance(poly, index.edges[m], n, p[0], p[1])
            assert abs(d - _reference_distance(world.obstacles[m], p)) < 1e-9
            h = 1e-6
            dx = polygon_distance(poly, index.edges[m], n, p[0] + h, p[1])[0]
            dy = polygon_distance(poly, index.edges[m], n, p[0], p[1] + h)[0]
            np.testing.assert_allclose([(dx - d) / h, (dy - d) / h], [gx, gy], atol=1e-4)


def _brute(world: World, x: np.ndarray, features: int, points: int, reach: float):
    """Every corner's ``features`` smallest distances and every body's ``points`` smallest vertex distances, by
    looking at everything."""
    index = ObstacleIndex.build(world)
    edges = index.edges
    polys = body_polygons(x, P)  # [N, 2, 4, 2]
    x0, y0, x1, y1 = world.bounds
    corner = np.empty(polys.shape[:3] + (features,))
    for i, j, k in np.ndindex(polys.shape[:3]):
        px, py = polys[i, j, k]
        d = [px - x0, x1 - px, py - y0, y1 - py]
        d += [polygon_distance(index.polygons[m], edges[m], int(index.counts[m]), px, py)[0]
              for m in range(len(world.obstacles))]
        corner[i, j, k] = np.minimum(np.sort(d)[:features], reach)
    verts = np.concatenate(world.obstacles)
    vertex = np.empty(polys.shape[:2] + (points,))
    for i, j in np.ndindex(polys.shape[:2]):
        d = np.sort([_rect_distance(polys[i, j], v) for v in verts])
        d = d[d < reach]
        vertex[i, j] = np.pad(d[:points], (0, max(0, points - len(d[:points]))), constant_values=np.inf)
    return corner, vertex


def _rect_distance(rect: np.ndarray, v: np.ndarray) -> float:
    """Signed distance from ``v`` to a counter-clockwise rectangle, by its edges."""
    edges = edge_table(rect[None], np.array([4]))[0]
    return polygon_distance(rect, edges, 4, v[0], v[1])[0]


def test_the_index_finds_each_corners_nearest_obstacles_and_each_bodys_nearest_vertices():
    world = _world(2)
    index = ObstacleIndex.build(world)
    rng = np.random.default_rng(3)
    x = np.column_stack((rng.uniform(-10, 10, (60, 2)), rng.uniform(-np.pi, np.pi, 60)))
    x = np.column_stack((x, x[:, 2] + rng.uniform(-0.8, 0.8, 60)))
    found = index.terms(x, P, 2, 5)
    corner, vertex = _brute(world, x, 2, 5, index.reach)
    np.testing.assert_allclose(found.corner_values, corner, atol=1e-9)
    near = np.isfinite(vertex)
    np.testing.assert_allclose(found.point_values[near], vertex[near], atol=1e-9)
    # A slot with no vertex within reach holds a point far ahead of its body: a term that never matters.
    assert (found.point_values[~near] > 100.0).all()
    # And the corner models are exact at the corners they were made at.
    polys = body_polygons(x, P)
    models = found.corner_models
    values = models[..., 0] * polys[..., None, 0] + models[..., 1] * polys[..., None, 1] + models[..., 2]
    np.testing.assert_allclose(values, found.corner_values, atol=1e-9)


def test_the_kernels_corners_are_the_outlines_corners():
    # The kernels place the corners themselves: with only the map's edges near, each corner's nearest feature is
    # its distance to the nearest edge of the bounds, which tells where the kernel put it.
    rng = np.random.default_rng(5)
    x = np.column_stack((rng.uniform(-0.5, 0.5, (80, 2)), rng.uniform(-3, 3, (80, 2))))
    polys = body_polygons(x, P)
    found = ObstacleIndex.build(World.build((-5.0, -5.0, 5.0, 5.0), [])).terms(x, P, 1, 1)
    edge = np.minimum.reduce([polys[..., 0] + 5, 5 - polys[..., 0], polys[..., 1] + 5, 5 - polys[..., 1]])
    near = edge < 1.0
    assert near.sum() > 40
    np.testing.assert_allclose(found.corner_values[..., 0][near], edge[near], atol=1e-12)
