"""The exact clearance terms' inner loops, compiled (numba): what the optimisers' clearance rows are made of.

Two convex outlines that do not overlap are nearest at a vertex of one of them. So a body rectangle's clearance
from the map is the smaller of two kinds of terms, each exact:

- the distance from an *obstacle vertex* to the rectangle (the rectangle's signed distance, a smooth function of
  the rig's state that the optimisers evaluate themselves, :func:`stack.optim.exact_clearance.rectangle_sdf`);
- the distance from a *body corner* to the obstacles (found here, exactly, to the polygons and the map edge, and
  handed to the optimisers as an affine model at the corner: the signed distance to a convex set is a convex
  function, so the model is exact at the corner and never promises more than the obstacle leaves anywhere).

These loops find, for many states at once, both kinds of terms: each corner's models to its ``features`` nearest
obstacles (polygons or map edges) and each body's ``points`` nearest obstacle vertices, through the buckets of
:class:`stack.core.obstacle_index.ObstacleIndex`, and the terms' values there.

Compiled on first use and cached on disk beside this file (numba's ``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from stack.core.footprint_kernels import corner_of, trailer_axle_of


@njit(cache=True)
def body_frame(x, body, hitch_offset, trailer_wheelbase):  # pragma: no cover - compiled
    """``(ax, ay, cos, sin)``: the axle and heading of ``body`` (0 the car, 1 the trailer) of state ``x[4]``."""
    if body == 0:
        return x[0], x[1], math.cos(x[2]), math.sin(x[2])
    tx, ty = trailer_axle_of(x[0], x[1], x[2], x[3], hitch_offset, trailer_wheelbase)
    return tx, ty, math.cos(x[3]), math.sin(x[3])


@njit(cache=True)
def rectangle_sdf(ax, ay, c, s, ahead, behind, half_width, px, py):  # pragma: no cover - compiled
    """Signed distance from the point ``(px, py)`` to the rectangle ``ahead``/``behind`` of its axle ``(ax, ay)``
    along heading ``(c, s)`` and ``half_width`` across it, negative inside (the numeric twin of
    :func:`stack.optim.exact_clearance.rectangle_sdf`)."""
    dx, dy = px - ax, py - ay
    qx = abs(c * dx + s * dy - 0.5 * (ahead - behind)) - 0.5 * (ahead + behind)
    qy = abs(c * dy - s * dx) - half_width
    ox, oy = max(qx, 0.0), max(qy, 0.0)
    return math.sqrt(ox * ox + oy * oy) + min(max(qx, qy), 0.0)


@njit(cache=True)
def polygon_distance(poly, edges, n, px, py):  # pragma: no cover - compiled
    """``(d, gx, gy)``: the signed distance from ``(px, py)`` to the convex counter-clockwise polygon ``poly[:n]``
    (negative inside) and its gradient (the unit vector from the nearest boundary point; inside, the outward
    normal of the nearest edge). ``edges[:n]`` are its edges' ``(e_x, e_y, 1 / |e|^2, n_x, n_y)``, ``e`` from
    vertex i to i + 1 and ``n`` the unit outward normal (:func:`edge_table`): no square root per edge."""
    best_s, bnx, bny = -np.inf, 0.0, 0.0
    d2_min, qx, qy = np.inf, px, py
    outside = False
    for i in range(n):
        inv = edges[i, 2]
        if inv <= 0.0:
            continue
        ax, ay, ex, ey = poly[i, 0], poly[i, 1], edges[i, 0], edges[i, 1]
        rx, ry = px - ax, py - ay
        side = edges[i, 3] * rx + edges[i, 4] * ry
        if side > 0.0:
            outside = True
        if side > best_s:
            best_s, bnx, bny = side, edges[i, 3], edges[i, 4]
        t = min(max((rx * ex + ry * ey) * inv, 0.0), 1.0)
        dx, dy = rx - t * ex, ry - t * ey
        d2 = dx * dx + dy * dy
        if d2 < d2_min:
            d2_min, qx, qy = d2, ax + t * ex, ay + t * ey
    if not outside or d2_min <= 0.0:
        return best_s, bnx, bny
    d = math.sqrt(d2_min)
    return d, (px - qx) / d, (py - qy) / d


def edge_table(polygons: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """``[M, V, 5]`` per polygon edge ``(e_x, e_y, 1 / |e|^2, n_x, n_y)`` (see :func:`polygon_distance`); a
    zero-length edge (the padding) has ``1 / |e|^2 = 0``."""
    nxt = np.empty_like(polygons)
    for m, n in enumerate(counts):
        nxt[m, :n] = np.roll(polygons[m, :n], -1, axis=0)
        nxt[m, n:] = polygons[m, n:]
    e = nxt - polygons
    length2 = np.sum(e * e, axis=-1)
    safe = np.where(length2 > 0.0, length2, 1.0)
    inv = np.where(length2 > 0.0, 1.0 / safe, 0.0)
    normal = np.stack((e[..., 1], -e[..., 0]), axis=-1) / np.sqrt(safe)[..., None]
    return np.ascontiguousarray(np.concatenate((e, inv[..., None], normal), axis=-1))


@njit(cache=True)
def _bucket(v, lo, size, count):  # pragma: no cover - compiled
    """The bucket along one axis that holds coordinate ``v`` (clipped to the grid)."""
    k = int(math.floor((v - lo) / size))
    return min(max(k, 0), count - 1)


@njit(cache=True)
def _keep(values, rows, value, a, b, c):  # pragma: no cover - compiled
    """Insert ``value`` with its payload ``(a, b, c)`` into the ascending ``values`` (payloads ``rows[k, :]``) if
    it is among the smallest kept; element by element (slice assignments cost ten times as much, measured)."""
    k = values.shape[0]
    if value >= values[k - 1]:
        return
    i = k - 1
    while i > 0 and values[i - 1] > value:
        values[i] = values[i - 1]
        for j in range(rows.shape[1]):
            rows[i, j] = rows[i - 1, j]
        i -= 1
    values[i] = value
    rows[i, 0] = a
    rows[i, 1] = b
    if rows.shape[1] > 2:
        rows[i, 2] = c


@njit(cache=True)
def corner_models_into(states, hitch_offset, trailer_wheelbase, extents, bounds, polygons, edges, counts, boxes,
                       grid,
                       poly_start, poly_ids, reach, models, values):  # pragma: no cover - compiled
    """Each body corner's affine models to its ``F`` nearest obstacles: ``models[N, 2, 4, F, 3]`` as
    ``(g_x, g_y, a)`` (distance ~ g . corner + a) and their values ``values[N, 2, 4, F]`` at states ``x[N, 4]``.

    ``extents[2, 3]`` are the bodies' (ahead, behind, half width); ``bounds`` the map's; ``polygons[M, V, 2]``,
    ``edges[M, V, 5]`` (:func:`edge_table`), ``counts[M]`` and ``boxes[M, 4]`` (their
    bounding boxes) the obstacles; ``grid`` = (x0, y0, size, nx, ny) the
    buckets, ``poly_ids[poly_start[b]:poly_start[b + 1]]`` the polygons within ``reach`` of bucket b. The map's four
    edges are features of their own. Fewer than F features within ``reach``: the rest are the constant ``reach``.
    Corners as :func:`corner_of` numbers them.
    """
    nf = models.shape[3]
    kept = np.empty(nf)
    feat = np.empty((nf, 3))
    x0, y0, size, nbx, nby = grid[0], grid[1], grid[2], int(grid[3]), int(grid[4])
    for i in range(states.shape[0]):
        for body in range(2):
            ax, ay, c, s = body_frame(states[i], body, hitch_offset, trailer_wheelbase)
            ahead, behind, half_width = extents[body, 0], extents[body, 1], extents[body, 2]
            for k in range(4):
                px, py = corner_of(ax, ay, c, s, ahead, behind, half_width, k)
                kept[:] = np.inf
                # The map's edges: the outside of the bounds, one half-plane each.
                for e in range(4):
                    if e == 0:
                        d, gx, gy = px - bounds[0], 1.0, 0.0
                    elif e == 1:
                        d, gx, gy = bounds[2] - px, -1.0, 0.0
                    elif e == 2:
                        d, gx, gy = py - bounds[1], 0.0, 1.0
                    else:
                        d, gx, gy = bounds[3] - py, 0.0, -1.0
                    _keep(kept, feat, d, gx, gy, d - gx * px - gy * py)
                b = _bucket(py, y0, size, nby) * nbx + _bucket(px, x0, size, nbx)
                for q in range(poly_start[b], poly_start[b + 1]):
                    m = poly_ids[q]
                    # The bounding box's distance is a lower bound: skip what cannot be among the nearest.
                    bx = max(boxes[m, 0] - px, 0.0, px - boxes[m, 2])
                    by = max(boxes[m, 1] - py, 0.0, py - boxes[m, 3])
                    if bx * bx + by * by >= kept[nf - 1] * kept[nf - 1]:
                        continue
                    d, gx, gy = polygon_distance(polygons[m], edges[m], counts[m], px, py)
                    _keep(kept, feat, d, gx, gy, d - gx * px - gy * py)
                for f in range(nf):
                    if kept[f] < reach:
                        models[i, body, k, f, 0] = feat[f, 0]
                        models[i, body, k, f, 1] = feat[f, 1]
                        models[i, body, k, f, 2] = feat[f, 2]
                        values[i, body, k, f] = kept[f]
                    else:
                        models[i, body, k, f, 0] = 0.0
                        models[i, body, k, f, 1] = 0.0
                        models[i, body, k, f, 2] = reach
                        values[i, body, k, f] = reach


@njit(cache=True)
def nearest_vertices_into(states, hitch_offset, trailer_wheelbase, extents, vertices, grid, vert_start, reach,
                          far, points, values):  # pragma: no cover - compiled
    """Each body's ``K`` obstacle vertices nearest to its rectangle: ``points[N, 2, K, 2]`` and their signed
    distances ``values[N, 2, K]`` at states ``x[N, 4]`` (ascending).

    ``vertices`` are sorted by bucket, ``vertices[vert_start[b]:vert_start[b + 1]]`` those in bucket b (``grid``
    as in :func:`corner_models_into`). Only vertices within ``reach`` of the body are kept; the rest of the K are
    points ``far`` ahead of the body (a term that never matters).
    """
    nk = points.shape[2]
    kept = np.empty(nk)
    which = np.empty((nk, 2))
    x0, y0, size, nbx, nby = grid[0], grid[1], grid[2], int(grid[3]), int(grid[4])
    for i in range(states.shape[0]):
        for body in range(2):
            ax, ay, c, s = body_frame(states[i], body, hitch_offset, trailer_wheelbase)
            ahead, behind, half_width = extents[body, 0], extents[body, 1], extents[body, 2]
            # The rectangle's bounding box grown by reach: the buckets that can hold a vertex within reach.
            lo_x = lo_y = np.inf
            hi_x = hi_y = -np.inf
            for k in range(4):
                px, py = corner_of(ax, ay, c, s, ahead, behind, half_width, k)
                lo_x, hi_x, lo_y, hi_y = min(lo_x, px), max(hi_x, px), min(lo_y, py), max(hi_y, py)
            bx0, bx1 = _bucket(lo_x - reach, x0, size, nbx), _bucket(hi_x + reach, x0, size, nbx)
            by0, by1 = _bucket(lo_y - reach, y0, size, nby), _bucket(hi_y + reach, y0, size, nby)
            kept[:] = reach
            for k in range(nk):
                which[k, 0], which[k, 1] = ax + far * c, ay + far * s
            for by in range(by0, by1 + 1):
                for bx in range(bx0, bx1 + 1):
                    b = by * nbx + bx
                    for q in range(vert_start[b], vert_start[b + 1]):
                        vx, vy = vertices[q, 0], vertices[q, 1]
                        d = rectangle_sdf(ax, ay, c, s, ahead, behind, half_width, vx, vy)
                        _keep(kept, which, d, vx, vy, 0.0)
            for k in range(nk):
                points[i, body, k, 0] = which[k, 0]
                points[i, body, k, 1] = which[k, 1]
                values[i, body, k] = rectangle_sdf(ax, ay, c, s, ahead, behind, half_width, which[k, 0],
                                                   which[k, 1])


@njit(cache=True)
def soft_rows_into(corner_values, point_values, sharpness, rows, least):  # pragma: no cover - compiled
    """Each body's soft minimum of its terms ``rows[N, 2]`` (shifted by the smallest, ``least[N, 2]``), from the
    corner terms ``corner_values[N, 2, 4, F]`` and the vertex terms ``point_values[N, 2, K]``: the numbers
    :func:`stack.optim.blocks.soft_min_np` gives, without numpy's per-call cost on small arrays."""
    nf, nk = corner_values.shape[3], point_values.shape[2]
    for i in range(corner_values.shape[0]):
        for body in range(2):
            m = np.inf
            for k in range(4):
                for f in range(nf):
                    m = min(m, corner_values[i, body, k, f])
            for q in range(nk):
                m = min(m, point_values[i, body, q])
            total = 0.0
            for k in range(4):
                for f in range(nf):
                    total += math.exp(-sharpness * (corner_values[i, body, k, f] - m))
            for q in range(nk):
                total += math.exp(-sharpness * (point_values[i, body, q] - m))
            least[i, body] = m
            rows[i, body] = m - math.log(total) / sharpness
