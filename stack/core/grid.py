"""Occupancy grids: the paper's binary map, its inflation, the centre-line test and a distance field."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stack.core.cells import cell_lookup
from stack.core.geometry import points_in_convex
from stack.core.world import World

MAX_CELLS = 50_000_000
"""Refuse grids larger than this (about 50 MB as booleans, 400 MB as a float distance field)."""


@dataclass(frozen=True, slots=True)
class OccupancyGrid:
    """A binary occupancy map; cell ``[iy, ix]`` covers ``origin + res * ([ix, iy], [ix+1, iy+1])``."""

    origin: tuple[float, float]
    """Lower-left corner (x_min, y_min) [m]."""
    resolution: float
    """Cell size [m]."""
    occupied: np.ndarray
    """``[ny, nx]`` booleans, True where occupied."""

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """x and y coordinates of the cell centres, ``[nx]`` and ``[ny]``."""
        ny, nx = self.occupied.shape
        return (self.origin[0] + (np.arange(nx) + 0.5) * self.resolution,
                self.origin[1] + (np.arange(ny) + 0.5) * self.resolution)

    def is_occupied(self, points: np.ndarray) -> np.ndarray:
        """Whether points ``[..., 2]`` fall in an occupied cell; points off the map count as occupied."""
        return cell_lookup(self.occupied, self.origin, self.resolution, points, True)


def grid_shape(world: World) -> tuple[int, int]:
    """``(ny, nx)`` of the world's grid at its resolution."""
    x0, y0, x1, y1 = world.bounds
    return int(np.ceil((y1 - y0) / world.resolution - 1e-9)), int(np.ceil((x1 - x0) / world.resolution - 1e-9))


def rasterise(world: World) -> OccupancyGrid:
    """The binary occupancy map: a cell is occupied when its centre lies in an obstacle."""
    ny, nx = grid_shape(world)
    if ny * nx > MAX_CELLS:
        raise ValueError(f"map of {ny} x {nx} cells exceeds {MAX_CELLS} cells")
    grid = OccupancyGrid((world.bounds[0], world.bounds[1]), world.resolution, np.zeros((ny, nx), dtype=bool))
    xs, ys = grid.cell_centres()
    for poly in world.obstacles:
        lo, hi = poly.min(axis=0), poly.max(axis=0)
        cols = np.nonzero((xs >= lo[0]) & (xs <= hi[0]))[0]
        rows = np.nonzero((ys >= lo[1]) & (ys <= hi[1]))[0]
        if cols.size == 0 or rows.size == 0:
            continue
        px, py = np.meshgrid(xs[cols], ys[rows])
        inside = points_in_convex(np.stack((px, py), axis=-1), poly)
        grid.occupied[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1] |= inside
    grid.occupied.setflags(write=False)
    return grid


def inflate(grid: OccupancyGrid, radius: float) -> OccupancyGrid:
    """The paper's inflated map: every cell within ``radius`` of an occupied cell (or the map edge) is occupied."""
    # In cell units with a tolerance: 1.0 m / 0.1 m must keep the cells exactly at the radius.
    r_cells = radius / grid.resolution
    r = int(np.floor(r_cells + 1e-9))
    yy, xx = np.mgrid[-r:r + 1, -r:r + 1]
    disc = xx**2 + yy**2 <= r_cells**2 + 1e-9
    padded = np.pad(grid.occupied, r, constant_values=True)
    from scipy import ndimage  # here: the sinks unpickle grids and never need it (0.2 s of imports, measured)
    grown = ndimage.binary_dilation(padded, structure=disc)[r:-r or None, r:-r or None] if r > 0 else grid.occupied
    grown = np.asarray(grown)
    grown.setflags(write=False)
    return OccupancyGrid(grid.origin, grid.resolution, grown)


def centreline_collides(inflated: OccupancyGrid, points: np.ndarray) -> np.ndarray:
    """The paper's collision test (Section IV-D): any centre-line point ``[..., K, 2]`` in the inflated map."""
    return inflated.is_occupied(points).any(axis=-1)


@dataclass(frozen=True, slots=True)
class DistanceField:
    """Signed Euclidean distance from each cell centre to the obstacle boundary, for heuristics and soft constraints."""

    origin: tuple[float, float]
    """Lower-left corner [m]."""
    resolution: float
    """Cell size [m]."""
    distance: np.ndarray
    """``[ny, nx]`` free cells: distance to the nearest occupied cell centre minus half a cell [m]; occupied
    cells: minus (distance to the nearest free cell centre minus half a cell), so -0.5 cell at the boundary."""

    def at(self, points: np.ndarray) -> np.ndarray:
        """Bilinearly interpolated signed clearance at points ``[..., 2]``; 0 off the map."""
        gx = (points[..., 0] - self.origin[0]) / self.resolution - 0.5
        gy = (points[..., 1] - self.origin[1]) / self.resolution - 0.5
        ny, nx = self.distance.shape
        inside = (gx >= -0.5) & (gx <= nx - 0.5) & (gy >= -0.5) & (gy <= ny - 0.5)
        from scipy import ndimage  # see inflate
        vals = ndimage.map_coordinates(self.distance, [np.ravel(gy), np.ravel(gx)], order=1, mode="nearest")
        return np.where(inside, vals.reshape(np.shape(gx)), 0.0)


def distance_field(grid: OccupancyGrid) -> DistanceField:
    """Signed distance field of a grid, the map edge counting as an obstacle.

    Signed rather than clamped at 0 inside obstacles: a tracker whose body a disturbance has already pushed
    into an obstacle needs a gradient that points out of it, and a flat 0 has none.
    """
    padded = np.pad(grid.occupied, 1, constant_values=True)
    from scipy import ndimage  # see inflate
    outside = ndimage.distance_transform_edt(~padded)[1:-1, 1:-1]
    inside = ndimage.distance_transform_edt(padded)[1:-1, 1:-1]
    d = np.where(grid.occupied, 0.5 - inside, outside - 0.5) * grid.resolution
    d.setflags(write=False)
    return DistanceField(grid.origin, grid.resolution, d)
