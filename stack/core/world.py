"""The static world: map bounds and convex obstacles, with exact footprint clearance."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stack.core.cells import cell_lookup
from stack.core.footprint import body_polygons
from stack.core.geometry import counter_clockwise, separation, signed_distance
from stack.core.vehicle import VehicleParams


@dataclass(frozen=True, slots=True)
class World:
    """Map bounds, obstacles and the occupancy-grid resolution. Everything outside the bounds is occupied."""

    bounds: tuple[float, float, float, float]
    """(x_min, y_min, x_max, y_max) [m]."""
    obstacles: tuple[np.ndarray, ...]
    """Convex obstacle polygons, each ``[n, 2]`` counter-clockwise [m]."""
    resolution: float = 0.1
    """Occupancy-grid cell size [m]."""

    @staticmethod
    def build(bounds, obstacles, resolution: float = 0.1) -> "World":
        """Normalise vertex order and freeze the arrays."""
        polys = []
        for o in obstacles:
            poly = counter_clockwise(np.asarray(o, dtype=float))
            poly.setflags(write=False)
            polys.append(poly)
        return World(tuple(float(b) for b in bounds), tuple(polys), float(resolution))

    def obstacle_groups(self) -> list[np.ndarray]:
        """Obstacles stacked by vertex count, ``[M_k, n_k, 2]``, for vectorised checks."""
        by_n: dict[int, list[np.ndarray]] = {}
        for poly in self.obstacles:
            by_n.setdefault(len(poly), []).append(poly)
        return [np.stack(v) for v in by_n.values()]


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
    groups: tuple[np.ndarray, ...]
    """Obstacles stacked by vertex count."""
    centres: tuple[np.ndarray, ...]
    """Bounding-circle centres of each group ``[M_k, 2]``."""
    radii: tuple[np.ndarray, ...]
    """Bounding-circle radii of each group ``[M_k]``."""

    @staticmethod
    def build(world: World, params: VehicleParams) -> "FootprintChecker":
        groups = tuple(world.obstacle_groups())
        centres = tuple(g.mean(axis=1) for g in groups)
        radii = tuple(np.linalg.norm(g - c[:, None, :], axis=-1).max(axis=1) for g, c in zip(groups, centres))
        return FootprintChecker(world, params, groups, centres, radii)

    def polygon_clearance(self, polys: np.ndarray) -> np.ndarray:
        """Exact signed distance from convex polygons ``[..., n, 2]`` to the nearest obstacle or map edge ``[...]``."""
        out = bounds_clearance(polys, self.world.bounds)
        for g in self.groups:
            out = np.minimum(out, signed_distance(polys[..., None, :, :], g).min(axis=-1))
        return out

    def clearance(self, x: np.ndarray) -> np.ndarray:
        """Exact minimum distance from either body to any obstacle or the map edge ``[...]``; negative inside."""
        return self.polygon_clearance(body_polygons(np.asarray(x, dtype=float), self.params)).min(axis=-1)

    def collides(self, x: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Whether either body comes closer than ``margin`` to an obstacle or the map edge ``[...]``.

        Cheaper than :meth:`clearance`: bounding circles cull far obstacles and the separating-axis
        gap (a lower bound of the distance) settles most of the rest.
        """
        x = np.asarray(x, dtype=float)
        polys = body_polygons(x, self.params)
        hit = bounds_clearance(polys, self.world.bounds).min(axis=-1) < margin
        flat = polys.reshape(-1, 2, 4, 2)
        hit_flat = hit.reshape(-1).copy()
        body_c = flat.mean(axis=-2)  # [F, 2, 2]
        body_r = np.linalg.norm(flat - body_c[..., None, :], axis=-1).max(axis=-1)  # [F, 2]
        for g, c, r in zip(self.groups, self.centres, self.radii):
            near = np.linalg.norm(body_c[:, :, None, :] - c, axis=-1) < body_r[..., None] + r + margin  # [F, 2, M]
            f, b, m = np.nonzero(near & ~hit_flat[:, None, None])
            if f.size == 0:
                continue
            sep = separation(flat[f, b], g[m])
            if margin > 0.0:
                close = sep < margin
                sep[close] = signed_distance(flat[f[close], b[close]], g[m[close]])
            hit_flat[f[sep < margin]] = True
        return hit_flat.reshape(hit.shape)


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
        return values - self.resolution / np.sqrt(2.0)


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
