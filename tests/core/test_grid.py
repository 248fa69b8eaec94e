"""Occupancy grids: rasterisation, the paper's inflation, the centre-line test and the distance field."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.core.geometry import box_polygon
from stack.core.grid import (
    MAX_CELLS,
    OccupancyGrid,
    centreline_collides,
    distance_field,
    grid_shape,
    inflate,
    rasterise,
)
from stack.core.world import World


def _cell_centres_2d(grid: OccupancyGrid):
    xs, ys = grid.cell_centres()
    return np.meshgrid(xs, ys)  # [ny, nx] each, matching grid.occupied


def test_grid_shape_rounds_partial_cells_up():
    assert grid_shape(World.build((0, 0, 10, 5), [], 0.1)) == (50, 100)
    assert grid_shape(World.build((0, 0, 1.05, 0.3), [], 0.1)) == (3, 11)


def test_rasterise_an_axis_aligned_box_marks_exactly_the_cells_inside():
    # Box x in [1.0, 2.0], y in [1.0, 1.5] on a 0.1 m grid from the origin: 10 x 5 cells, centres 0.05 inside.
    world = World.build((0, 0, 4, 3), [box_polygon(1.5, 1.25, 1.0, 0.5, 0.0)], 0.1)
    grid = rasterise(world)
    assert grid.occupied.shape == (30, 40)
    expected = np.zeros((30, 40), dtype=bool)
    expected[10:15, 10:20] = True
    np.testing.assert_array_equal(grid.occupied, expected)
    assert not grid.occupied.flags.writeable


def test_rasterise_marks_a_cell_iff_its_centre_is_inside():
    tri = np.array([[0.3, 0.2], [2.7, 0.9], [1.1, 2.6]])
    world = World.build((0, 0, 3, 3), [box_polygon(2.0, 2.0, 1.3, 0.7, 0.6), tri], 0.1)
    grid = rasterise(world)
    cx, cy = _cell_centres_2d(grid)
    expected = np.zeros_like(grid.occupied)
    for poly in world.obstacles:
        # Half-plane test written out independently of the library's containment helper.
        inside = np.ones_like(expected)
        for a, b in zip(poly, np.roll(poly, -1, axis=0)):
            inside &= (b[0] - a[0]) * (cy - a[1]) - (b[1] - a[1]) * (cx - a[0]) >= 0
        expected |= inside
    np.testing.assert_array_equal(grid.occupied, expected)
    # And the covered area is close to the true area (within the perimeter times a cell).
    area = grid.occupied.sum() * 0.01
    (ax, ay), (bx, by) = tri[1] - tri[0], tri[2] - tri[0]
    true_area = 1.3 * 0.7 + 0.5 * abs(ax * by - ay * bx)
    assert abs(area - true_area) < 0.1 * 12


def test_is_occupied_counts_points_off_the_map():
    grid = rasterise(World.build((0, 0, 1, 1), [], 0.1))
    pts = np.array([[0.5, 0.5], [-0.01, 0.5], [0.5, 1.01], [1.2, -3.0]])
    assert grid.is_occupied(pts).tolist() == [False, True, True, True]


def test_rasterise_refuses_huge_maps():
    side = math.sqrt(MAX_CELLS) * 0.1 * 1.01
    with pytest.raises(ValueError, match="exceeds"):
        rasterise(World.build((0, 0, side, side), [], 0.1))


def _brute_inflate(occ: np.ndarray, res: float, radius: float) -> np.ndarray:
    """Cells within ``radius`` (centre to centre) of an occupied cell or of the ring of cells beyond the edge."""
    ny, nx = occ.shape
    pad = max(1, int(math.ceil(radius / res)) + 1)
    padded = np.pad(occ, pad, constant_values=True)
    src = np.argwhere(padded) - pad  # occupied (row, col), edge ring included, in the unpadded frame
    rows, cols = np.mgrid[0:ny, 0:nx]
    cells = np.stack((rows.ravel(), cols.ravel()), axis=-1)
    d = np.min(np.linalg.norm((cells[:, None, :] - src[None, :, :]) * res, axis=-1), axis=1)
    return (d <= radius + 1e-9).reshape(ny, nx)


@pytest.mark.parametrize("radius", [0.0, 0.1, 0.27, 0.35, 0.5, 1.0])
def test_inflate_matches_a_brute_force_disc_dilation(radius):
    rng = np.random.default_rng(30)
    occ = rng.random((34, 37)) < 0.01
    grid = OccupancyGrid((0.0, 0.0), 0.1, occ)
    inflated = inflate(grid, radius)
    np.testing.assert_array_equal(inflated.occupied, _brute_inflate(occ, 0.1, radius))
    assert np.all(inflated.occupied[occ])  # inflation only ever adds


def test_inflate_a_single_cell_gives_a_disc_including_cells_exactly_at_the_radius():
    # The paper's numbers: 1.0 m (half the trailer width) on a 0.1 m grid, so the cells 10 rows or columns away
    # are exactly at the radius. "Within radius" includes them; dropping them (a floating-point tie:
    # 100 * 0.1**2 > 1.0**2) would shrink the inflation of every axis-aligned wall by a whole cell.
    n, c = 61, 30
    occ = np.zeros((n, n), dtype=bool)
    occ[c, c] = True
    inflated = inflate(OccupancyGrid((0.0, 0.0), 0.1, occ), 1.0).occupied
    rows, cols = np.mgrid[0:n, 0:n]
    disc = (rows - c) ** 2 + (cols - c) ** 2 <= 100
    assert disc.sum() == 317  # lattice points with i^2 + j^2 <= 10^2
    interior = (rows >= 12) & (rows < n - 12) & (cols >= 12) & (cols < n - 12)  # away from the inflated map edge
    np.testing.assert_array_equal(inflated[interior], disc[interior])


def test_inflate_grows_the_map_edge_by_the_radius():
    inflated = inflate(OccupancyGrid((0.0, 0.0), 0.1, np.zeros((40, 50), dtype=bool)), 0.35).occupied
    # The ring beyond the edge is occupied; its centres sit 0.05 m outside, so cells with centres within 0.3 m of
    # the edge (three cells) are inflated and the rest stay free.
    expected = np.ones((40, 50), dtype=bool)
    expected[3:-3, 3:-3] = False
    np.testing.assert_array_equal(inflated, expected)


def test_centreline_collides_reduces_over_points():
    occ = np.zeros((10, 10), dtype=bool)
    occ[5, 5] = True
    grid = OccupancyGrid((0.0, 0.0), 0.1, occ)
    lines = np.array([[[0.11, 0.11], [0.55, 0.55]], [[0.11, 0.11], [0.21, 0.21]]])  # [2 lines, 2 points, 2]
    assert centreline_collides(grid, lines).tolist() == [True, False]


def test_distance_field_of_a_single_cell():
    occ = np.zeros((21, 31), dtype=bool)
    occ[10, 12] = True
    df = distance_field(OccupancyGrid((0.0, 0.0), 0.1, occ))
    rows, cols = np.mgrid[0:21, 0:31]
    to_cell = np.hypot(rows - 10, cols - 12) * 0.1
    # The map edge counts too: the ring of cells beyond it sits half a cell outside.
    to_edge = np.minimum.reduce([cols + 1, 31 - cols, rows + 1, 21 - rows]) * 0.1
    expected = np.minimum(to_cell, to_edge) - 0.05
    expected[10, 12] = -0.05  # inside: minus the distance to the nearest free cell centre, less half a cell
    np.testing.assert_allclose(df.distance, expected, atol=1e-12)


def test_distance_field_approximates_the_exact_distance_to_the_obstacles():
    box = box_polygon(5.0, 4.0, 2.0, 1.0, 0.4)
    world = World.build((0.0, 0.0, 10.0, 8.0), [box], 0.05)
    df = distance_field(rasterise(world))
    rng = np.random.default_rng(31)
    pts = rng.uniform([0.5, 0.5], [9.5, 7.5], (300, 2))
    # Exact distance to the rotated box: in its frame, the distance to an axis-aligned 2 x 1 rectangle.
    c, s = math.cos(0.4), math.sin(0.4)
    rel = pts - [5.0, 4.0]
    local = np.stack((c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]), axis=-1)
    q = np.abs(local) - [1.0, 0.5]
    to_box = np.hypot(np.maximum(q[:, 0], 0), np.maximum(q[:, 1], 0))
    to_edge = np.minimum.reduce([pts[:, 0], 10 - pts[:, 0], pts[:, 1], 8 - pts[:, 1]])
    exact = np.minimum(to_box, to_edge)
    free = np.max(q, axis=1) > 0  # outside the box
    err = df.at(pts[free]) - exact[free]
    assert np.max(np.abs(err)) <= 0.05 * 1.5  # within a cell and a half
    # Inside the box the field is minus the depth (the distance to the box outline).
    inner = rng.uniform(-1.0, 1.0, (200, 2)) * [0.95, 0.45]
    world_pts = np.stack((5.0 + c * inner[:, 0] - s * inner[:, 1], 4.0 + s * inner[:, 0] + c * inner[:, 1]), axis=-1)
    depth = np.min(np.array([1.0, 0.5]) - np.abs(inner), axis=1)
    assert np.max(np.abs(df.at(world_pts) + depth)) <= 0.05 * 1.5
    assert float(df.at(np.array([[-1.0, 3.0]]))[0]) == 0.0  # off the map


def test_distance_field_interpolates_cell_centre_values():
    occ = np.zeros((10, 10), dtype=bool)
    occ[0, :] = True
    df = distance_field(OccupancyGrid((0.0, 0.0), 0.2, occ))
    xs, ys = OccupancyGrid((0.0, 0.0), 0.2, occ).cell_centres()
    pts = np.stack(np.meshgrid(xs, ys), axis=-1)
    np.testing.assert_allclose(df.at(pts), df.distance, atol=1e-12)
    # Half-way between two cell centres: the mean of the two.
    mid = df.at(np.array([[xs[4], 0.5 * (ys[3] + ys[4])]]))[0]
    assert mid == pytest.approx(0.5 * (df.distance[3, 4] + df.distance[4, 4]))
