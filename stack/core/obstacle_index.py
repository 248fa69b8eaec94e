"""The map's obstacles bucketed for the optimisers' exact clearance (:mod:`stack.core.obstacle_kernels`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stack.core.footprint import body_extents
from stack.core.obstacle_kernels import corner_models_into, edge_table, nearest_vertices_into
from stack.core.vehicle import VehicleParams
from stack.core.world import World

REACH = 1.0
"""[m] How far the exact clearance terms look: an obstacle farther than this from a body is no term of its rows
(the optimisers' margins are tenths of a metre, and the terms are made again as the rig moves)."""
BUCKET = 1.0
"""[m] Bucket size of the index for the corners' obstacles (a corner looks in its own bucket)."""
VERTEX_BUCKET = 2.5
"""[m] Bucket size for the vertices (a body looks in every bucket its bounding box, grown by the reach, meets:
visiting the empty ones of 1 m buckets was most of the lookup, measured)."""
FAR = 1.0e3
"""[m] How far ahead of a body an unused vertex slot is put (its term is then nothing)."""


@dataclass(frozen=True, slots=True)
class CornerAndVertexTerms:
    """Both kinds of exact clearance terms of both bodies at ``N`` states (see :mod:`stack.core.obstacle_kernels`)."""

    corner_models: np.ndarray
    """``[N, 2, 4, F, 3]`` per body and corner, the affine models ``(g_x, g_y, a)`` of its F nearest obstacles."""
    corner_values: np.ndarray
    """``[N, 2, 4, F]`` those models' values at the corners: the exact signed distances [m]."""
    points: np.ndarray
    """``[N, 2, K, 2]`` per body its K nearest obstacle vertices."""
    point_values: np.ndarray
    """``[N, 2, K]`` their signed distances to the body [m]."""


@dataclass(frozen=True, slots=True)
class ObstacleIndex:
    """Obstacle polygons, their vertices and the map's edges, bucketed so that a point finds the polygons within
    :data:`REACH` of it and a body the vertices within reach of it without looking at the others."""

    bounds: np.ndarray
    """``[4]`` (x_min, y_min, x_max, y_max) [m]; outside is occupied."""
    polygons: np.ndarray
    """``[M, V, 2]`` the obstacles, counter-clockwise, padded with their last vertex."""
    edges: np.ndarray
    """``[M, V, 5]`` their edges (:func:`stack.core.obstacle_kernels.edge_table`)."""
    counts: np.ndarray
    """``[M]`` each obstacle's vertex count."""
    boxes: np.ndarray
    """``[M, 4]`` each obstacle's bounding box (x_min, y_min, x_max, y_max)."""
    grid: np.ndarray
    """``[5]`` the polygons' buckets: (x0, y0, size, nx, ny)."""
    poly_start: np.ndarray
    """``[B + 1]`` where each bucket's polygons start in :attr:`poly_ids`."""
    poly_ids: np.ndarray
    """The polygons within reach of each bucket, bucket after bucket."""
    vertex_grid: np.ndarray
    """``[5]`` the vertices' buckets, as :attr:`grid`."""
    vertices: np.ndarray
    """``[P, 2]`` every obstacle vertex, sorted by the bucket it lies in."""
    vert_start: np.ndarray
    """``[B + 1]`` where each bucket's vertices start in :attr:`vertices`."""
    reach: float = REACH
    """[m] What the terms look at (:data:`REACH`)."""

    @staticmethod
    def build(world: World, reach: float = REACH, bucket: float = BUCKET,
              vertex_bucket: float = VERTEX_BUCKET) -> "ObstacleIndex":
        """Bucket ``world``'s obstacles once."""
        x0, y0, x1, y1 = world.bounds
        nx, ny = max(1, int(np.ceil((x1 - x0) / bucket))), max(1, int(np.ceil((y1 - y0) / bucket)))
        m = len(world.obstacles)
        v = max((len(o) for o in world.obstacles), default=1)
        polygons, counts, boxes = np.zeros((m, v, 2)), np.zeros(m, dtype=np.int64), np.zeros((m, 4))
        members: list[list[int]] = [[] for _ in range(nx * ny)]
        for i, o in enumerate(world.obstacles):
            polygons[i, :len(o)], polygons[i, len(o):], counts[i] = o, o[-1], len(o)
            boxes[i] = (*o.min(axis=0), *o.max(axis=0))
            lo = np.clip(np.floor((boxes[i, :2] - reach - (x0, y0)) / bucket).astype(int), 0, (nx - 1, ny - 1))
            hi = np.clip(np.floor((boxes[i, 2:] + reach - (x0, y0)) / bucket).astype(int), 0, (nx - 1, ny - 1))
            for by in range(lo[1], hi[1] + 1):
                for bx in range(lo[0], hi[0] + 1):
                    members[by * nx + bx].append(i)
        poly_start = np.concatenate(([0], np.cumsum([len(b) for b in members]))).astype(np.int64)
        poly_ids = np.array([i for b in members for i in b], dtype=np.int64)
        # Once each: touching obstacles share vertices, and a repeated one would take two of a body's slots.
        verts = np.unique(np.concatenate([o for o in world.obstacles]), axis=0) if m else np.zeros((0, 2))
        vx, vy = max(1, int(np.ceil((x1 - x0) / vertex_bucket))), max(1, int(np.ceil((y1 - y0) / vertex_bucket)))
        cells = (np.clip(np.floor((verts[:, 1] - y0) / vertex_bucket), 0, vy - 1) * vx
                 + np.clip(np.floor((verts[:, 0] - x0) / vertex_bucket), 0, vx - 1)).astype(np.int64)
        order = np.argsort(cells, kind="stable")
        vert_start = np.searchsorted(cells[order], np.arange(vx * vy + 1)).astype(np.int64)
        arrays = (np.asarray(world.bounds, dtype=float), polygons, edge_table(polygons, counts), counts, boxes,
                  np.array([x0, y0, bucket, nx, ny], dtype=float), poly_start, poly_ids,
                  np.array([x0, y0, vertex_bucket, vx, vy], dtype=float), np.ascontiguousarray(verts[order]),
                  vert_start)
        for a in arrays:
            a.setflags(write=False)
        return ObstacleIndex(*arrays, float(reach))

    def terms(self, states: np.ndarray, p: VehicleParams, features: int, points: int) -> CornerAndVertexTerms:
        """Both bodies' exact clearance terms at ``states[N, 4]``: ``features`` models per corner, ``points``
        vertices per body."""
        x = np.ascontiguousarray(np.asarray(states, dtype=float).reshape(-1, 4))
        n = len(x)
        extents = np.array(body_extents(p))
        models, values = np.empty((n, 2, 4, features, 3)), np.empty((n, 2, 4, features))
        corner_models_into(x, p.hitch_offset, p.trailer_wheelbase, extents, self.bounds, self.polygons, self.edges,
                           self.counts, self.boxes, self.grid, self.poly_start, self.poly_ids, self.reach, models, values)
        pts, pvals = np.empty((n, 2, points, 2)), np.empty((n, 2, points))
        nearest_vertices_into(x, p.hitch_offset, p.trailer_wheelbase, extents, self.vertices, self.vertex_grid,
                              self.vert_start, self.reach, FAR, pts, pvals)
        return CornerAndVertexTerms(models, values, pts, pvals)
