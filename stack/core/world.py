"""The static world: map bounds and convex obstacles, with exact footprint clearance."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stack.core.cells import cell_lookup
from stack.core.footprint import body_polygons
from stack.core.footprint_kernels import polygons_clearance, polygons_hit
from stack.core.geometry import counter_clockwise
from stack.core.moving import MovingObstacle
from stack.core.vehicle import VehicleParams


@dataclass(frozen=True, slots=True)
class World:
    """Map bounds, obstacles and the occupancy-grid resolution. Everything outside the bounds is occupied.

    The moving obstacles are carried along but are in none of the static forms (rasters, distance field,
    checkers): those describe what stands still.
    """

    bounds: tuple[float, float, float, float]
    """(x_min, y_min, x_max, y_max) [m]."""
    obstacles: tuple[np.ndarray, ...]
    """Convex obstacle polygons, each ``[n, 2]`` counter-clockwise [m]."""
    resolution: float = 0.1
    """Occupancy-grid cell size [m]."""
    moving: tuple[MovingObstacle, ...] = ()
    """Obstacles that move (:mod:`stack.core.moving`)."""

    @staticmethod
    def build(bounds, obstacles, resolution: float = 0.1, moving: tuple[MovingObstacle, ...] = ()) -> "World":
        """Normalise vertex order and freeze the arrays."""
        polys = []
        for o in obstacles:
            poly = counter_clockwise(np.asarray(o, dtype=float))
            poly.setflags(write=False)
            polys.append(poly)
        return World(tuple(float(b) for b in bounds), tuple(polys), float(resolution), tuple(moving))

    def with_obstacles(self, extra) -> "World":
        """The same world with the convex polygons ``extra`` standing still in it as well."""
        return World.build(self.bounds, list(self.obstacles) + list(extra), self.resolution, self.moving)


def bounds_clearance(polys: np.ndarray, bounds) -> np.ndarray:
    """Signed distance from polygons ``[..., n, 2]`` to the outside of the map (negative when a vertex is out)."""
    x0, y0, x1, y1 = bounds
    px, py = polys[..., 0], polys[..., 1]
    return np.minimum(np.minimum(px - x0, x1 - px), np.minimum(py - y0, y1 - py)).min(axis=-1)


@dataclass(frozen=True, slots=True)
class FootprintChecker:
    """Exact collision checks of both body rectangles against the world's polygons and bounds."""

    world: World
    """The map."""
    params: VehicleParams
    """Body dimensions."""
    padded: np.ndarray
    """``[M, V, 2]`` every obstacle, its vertices padded with its last one to the largest count V."""
    counts: np.ndarray
    """``[M]`` each obstacle's own vertex count."""
    centres: np.ndarray
    """``[M, 2]`` bounding-circle centres (the vertex mean)."""
    radii: np.ndarray
    """``[M]`` bounding-circle radii."""

    @staticmethod
    def build(world: World, params: VehicleParams) -> "FootprintChecker":
        v = max((len(o) for o in world.obstacles), default=1)
        padded = np.zeros((len(world.obstacles), v, 2))
        for i, o in enumerate(world.obstacles):
            padded[i, :len(o)], padded[i, len(o):] = o, o[-1]
        counts = np.array([len(o) for o in world.obstacles], dtype=np.int64)
        centres = np.array([o.mean(axis=0) for o in world.obstacles]).reshape(-1, 2)
        radii = np.array([np.linalg.norm(o - c, axis=-1).max() for o, c in zip(world.obstacles, centres)])
        return FootprintChecker(world, params, padded, counts, centres,
                                radii.reshape(-1))

    def polygon_clearance(self, polys: np.ndarray) -> np.ndarray:
        """Exact signed distance from convex polygons ``[..., n, 2]`` to the nearest obstacle or map edge ``[...]``."""
        polys = np.asarray(polys, dtype=float)
        flat = np.ascontiguousarray(polys.reshape((-1,) + polys.shape[-2:]))
        out = polygons_clearance(flat, np.asarray(self.world.bounds, dtype=float), self.padded, self.counts)
        return out.reshape(polys.shape[:-2])

    def clearance(self, x: np.ndarray) -> np.ndarray:
        """Exact minimum distance from either body to any obstacle or the map edge ``[...]``; negative inside."""
        return self.polygon_clearance(body_polygons(np.asarray(x, dtype=float), self.params)).min(axis=-1)

    def collides(self, x: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Whether either body comes closer than ``margin`` to an obstacle or the map edge ``[...]``.

        Cheaper than :meth:`clearance`: bounding circles cull far obstacles and the separating-axis
        gap (a lower bound of the distance) settles most of the rest, in compiled loops
        (:func:`~stack.core.footprint_kernels.polygons_hit`).
        """
        x = np.asarray(x, dtype=float)
        polys = np.ascontiguousarray(body_polygons(x, self.params).reshape(-1, 2, 4, 2))
        hit = polygons_hit(polys, np.asarray(self.world.bounds), self.padded, self.counts, self.centres, self.radii,
                           float(margin))
        return hit.reshape(x.shape[:-1])


@dataclass(frozen=True, slots=True)
class ExactClearanceGrid:
    """Exact distance from every grid-cell centre to the nearest obstacle or map edge (negative inside).

    Unlike a distance transform of the rasterised map this is exact at the centres, and because a
    distance is 1-Lipschitz, ``value(nearest centre) - res / sqrt(2)`` is a guaranteed lower bound of the
    clearance anywhere in that cell: a conservative test that never needs the obstacle polygons.
    """

    origin: tuple[float, float]
    """Lower-left corner [m]."""
    resolution: float
    """Cell size [m]."""
    distance: np.ndarray
    """``[ny, nx]`` exact signed distance at the cell centres [m], capped at ``cap``."""
    cap: float
    """Distances above this are stored as this [m]: a lower bound is only ever asked up to it."""

    def lower_bound(self, points: np.ndarray) -> np.ndarray:
        """A guaranteed lower bound of the clearance at ``points[..., 2]`` (-inf off the map)."""
        values = cell_lookup(self.distance, self.origin, self.resolution, points, -np.inf)
        return values - self.slack

    @property
    def slack(self) -> float:
        """How far the clearance anywhere in a cell may fall below its centre's value: half a cell diagonal [m]."""
        return self.resolution / np.sqrt(2.0)


def exact_clearance_grid(world: World, cap: float, resolution: float | None = None) -> ExactClearanceGrid:
    """Exact signed distance to the world's polygons and bounds at every cell centre, capped at ``cap``.

    Values above ``cap`` are stored as ``cap``: callers only ask "is it at least this much", and the cap
    confines each obstacle's work to its bounding box grown by ``cap``.
    """
    from stack.core.geometry import points_in_convex  # local to keep the module's import list short

    res = resolution or world.resolution
    x0, y0, x1, y1 = world.bounds
    xs = x0 + (np.arange(int(np.ceil((x1 - x0) / res - 1e-9))) + 0.5) * res
    ys = y0 + (np.arange(int(np.ceil((y1 - y0) / res - 1e-9))) + 0.5) * res
    d = np.minimum(np.minimum.outer(np.minimum(ys - y0, y1 - ys), np.minimum(xs - x0, x1 - xs)), cap)
    for poly in world.obstacles:
        lo, hi = poly.min(axis=0) - cap, poly.max(axis=0) + cap
        cols = np.nonzero((xs >= lo[0]) & (xs <= hi[0]))[0]
        rows = np.nonzero((ys >= lo[1]) & (ys <= hi[1]))[0]
        if cols.size == 0 or rows.size == 0:
            continue
        px, py = np.meshgrid(xs[cols], ys[rows])
        pts = np.stack((px, py), axis=-1)
        a, seg = poly, np.roll(poly, -1, axis=0) - poly
        rel = pts[..., None, :] - a
        t = np.clip(np.sum(rel * seg, axis=-1) / np.sum(seg * seg, axis=-1), 0.0, 1.0)
        dist = np.linalg.norm(rel - t[..., None] * seg, axis=-1).min(axis=-1)
        block = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
        d[block] = np.minimum(d[block], np.where(points_in_convex(pts, poly), -dist, dist))
    d.setflags(write=False)
    return ExactClearanceGrid((x0, y0), res, d, float(cap))
