"""The static world: map bounds and convex obstacles, with exact footprint clearance."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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
