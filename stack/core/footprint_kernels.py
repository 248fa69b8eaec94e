"""The footprint checks' inner loops, compiled (numba): disc centres, and exact body-versus-map contact.

The search asks these of a few branches of ten samples at a time, thousands of times a plan. As numpy
array expressions each call cost 60 us (disc centres) to 1.5 ms (the exact test of a few samples against
a car park's polygons: broadcasting, einsum and fancy indexing on tiny arrays), measured on the bench grids;
compiled loops do the same arithmetic in microseconds. They take plain arrays and floats, so the frozen
types that own the geometry (:class:`~stack.core.footprint.DiscCover`,
:class:`~stack.core.world.FootprintChecker`) keep their interfaces and call these.

Compiled on first use and cached on disk beside this file (numba's ``cache=True``), so a process after the
first loads them in milliseconds.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def trailer_axle_of(x_r, y_r, psi1, psi2, hitch_offset, trailer_wheelbase):  # pragma: no cover - compiled
    """:func:`stack.core.kinematics.trailer_axle_xy` of one state on numbers: ``L_H`` behind the rear axle to the
    hitch, ``L_T`` on to the trailer axle."""
    return (x_r - hitch_offset * math.cos(psi1) - trailer_wheelbase * math.cos(psi2),
            y_r - hitch_offset * math.sin(psi1) - trailer_wheelbase * math.sin(psi2))


@njit(cache=True)
def disc_centres_into(x, hitch_offset, trailer_wheelbase, on_trailer, offsets, out):  # pragma: no cover - compiled
    """Disc centres ``out[N, D, 2]`` of states ``x[N, 4]``: each body's axle plus the disc's offset along the
    body's heading. ``on_trailer[D]`` says whose disc it is, ``offsets[D]`` [m] how far along from the axle."""
    for i in range(x.shape[0]):
        c1, s1 = math.cos(x[i, 2]), math.sin(x[i, 2])
        c2, s2 = math.cos(x[i, 3]), math.sin(x[i, 3])
        tx, ty = trailer_axle_of(x[i, 0], x[i, 1], x[i, 2], x[i, 3], hitch_offset, trailer_wheelbase)
        for d in range(offsets.shape[0]):
            if on_trailer[d]:
                out[i, d, 0] = tx + offsets[d] * c2
                out[i, d, 1] = ty + offsets[d] * s2
            else:
                out[i, d, 0] = x[i, 0] + offsets[d] * c1
                out[i, d, 1] = x[i, 1] + offsets[d] * s1


@njit(cache=True)
def corner_of(ax, ay, c, s, ahead, behind, half_width, k):  # pragma: no cover - compiled
    """Corner ``k`` of the rectangle reaching ``ahead`` and ``behind`` its reference point ``(ax, ay)`` along the
    heading ``(c, s)`` and ``half_width`` to each side: front-right, front-left, rear-left, rear-right
    (counter-clockwise)."""
    lon = ahead if k < 2 else -behind
    lat = half_width if k == 1 or k == 2 else -half_width
    return ax + c * lon - s * lat, ay + s * lon + c * lat


@njit(cache=True)
def _rectangle_into(cx, cy, c, s, ahead, behind, half_width, out):  # pragma: no cover - compiled
    """:func:`stack.core.geometry.rectangles` of one reference point and heading ``(cos, sin)`` into ``out[4, 2]``
    (the corners of :func:`corner_of`)."""
    for k in range(4):
        out[k, 0], out[k, 1] = corner_of(cx, cy, c, s, ahead, behind, half_width, k)


@njit(cache=True)
def body_polygons_into(x, hitch_offset, trailer_wheelbase, car, trailer, out):  # pragma: no cover - compiled
    """Both body outlines ``out[N, 2, 4, 2]`` (car, trailer) of states ``x[N, 4]``; ``car`` and ``trailer`` are
    each body's ``(ahead, behind, half width)`` about its axle [m]."""
    for i in range(x.shape[0]):
        c1, s1 = math.cos(x[i, 2]), math.sin(x[i, 2])
        c2, s2 = math.cos(x[i, 3]), math.sin(x[i, 3])
        tx, ty = trailer_axle_of(x[i, 0], x[i, 1], x[i, 2], x[i, 3], hitch_offset, trailer_wheelbase)
        _rectangle_into(x[i, 0], x[i, 1], c1, s1, car[0], car[1], car[2], out[i, 0])
        _rectangle_into(tx, ty, c2, s2, trailer[0], trailer[1], trailer[2], out[i, 1])


@njit(cache=True)
def _projection(poly, n, ux, uy):  # pragma: no cover - compiled
    """Smallest and largest projection of the ``n`` vertices of ``poly`` on the axis ``(ux, uy)``."""
    lo = hi = poly[0, 0] * ux + poly[0, 1] * uy
    for k in range(1, n):
        v = poly[k, 0] * ux + poly[k, 1] * uy
        lo = min(lo, v)
        hi = max(hi, v)
    return lo, hi


@njit(cache=True)
def _largest_gap(a, na, b, nb, over_a):  # pragma: no cover - compiled
    """The largest projection gap of ``a`` and ``b`` over the edge normals of ``a`` (``over_a``) or ``b``."""
    best = -np.inf
    poly, n = (a, na) if over_a else (b, nb)
    for k in range(n):
        ex, ey = poly[(k + 1) % n, 0] - poly[k, 0], poly[(k + 1) % n, 1] - poly[k, 1]
        norm = math.hypot(ex, ey)
        ux, uy = ey / norm, -ex / norm
        amin, amax = _projection(a, na, ux, uy)
        bmin, bmax = _projection(b, nb, ux, uy)
        best = max(best, max(bmin - amax, amin - bmax))
    return best


@njit(cache=True)
def separation_of(a, na, b, nb):  # pragma: no cover - compiled
    """:func:`stack.core.geometry.separation` of two convex counter-clockwise polygons: positive, a lower bound of
    their distance; otherwise minus the penetration depth."""
    return max(_largest_gap(a, na, b, nb, True), _largest_gap(a, na, b, nb, False))


@njit(cache=True)
def _vertex_edge_distance(a, na, b, nb):  # pragma: no cover - compiled
    """Smallest distance from a vertex of ``a`` to an edge of ``b``."""
    best = np.inf
    for i in range(na):
        px, py = a[i, 0], a[i, 1]
        for k in range(nb):
            sx, sy = b[k, 0], b[k, 1]
            dx, dy = b[(k + 1) % nb, 0] - sx, b[(k + 1) % nb, 1] - sy
            t = min(1.0, max(0.0, ((px - sx) * dx + (py - sy) * dy) / max(dx * dx + dy * dy, 1e-300)))
            best = min(best, math.hypot(px - (sx + t * dx), py - (sy + t * dy)))
    return best


@njit(cache=True)
def polygons_hit(polys, bounds, obstacles, counts, centres, radii, margin):  # pragma: no cover - compiled
    """Whether any body ``polys[F, B, 4, 2]`` of each sample comes closer than ``margin`` to the map edge
    ``bounds = (x0, y0, x1, y1)`` or an obstacle ``obstacles[M, V, 2]`` (the first ``counts[m]`` vertices, with
    bounding circles ``centres[M, 2]``, ``radii[M]``): ``hit[F]``.

    The test :meth:`stack.core.world.FootprintChecker.collides` makes: bounding circles cull far obstacles, the
    separating-axis gap settles the rest, and the exact distance only where that gap is below the margin.
    """
    x0, y0, x1, y1 = bounds[0], bounds[1], bounds[2], bounds[3]
    hit = np.zeros(polys.shape[0], dtype=np.bool_)
    for f in range(polys.shape[0]):
        for b in range(polys.shape[1]):
            body = polys[f, b]
            cx = cy = 0.0
            for k in range(4):
                px, py = body[k, 0], body[k, 1]
                if min(min(px - x0, x1 - px), min(py - y0, y1 - py)) < margin:
                    hit[f] = True
                cx += 0.25 * px
                cy += 0.25 * py
            if hit[f]:
                break
            reach = 0.0
            for k in range(4):
                reach = max(reach, math.hypot(body[k, 0] - cx, body[k, 1] - cy))
            for m in range(obstacles.shape[0]):
                if math.hypot(cx - centres[m, 0], cy - centres[m, 1]) >= reach + radii[m] + margin:
                    continue
                obstacle, n = obstacles[m], counts[m]
                gap = separation_of(body, 4, obstacle, n)
                if gap < margin and (gap <= 0.0 or min(_vertex_edge_distance(body, 4, obstacle, n),
                                                       _vertex_edge_distance(obstacle, n, body, 4)) < margin):
                    hit[f] = True
                    break
            if hit[f]:
                break
    return hit


@njit(cache=True)
def polygons_clearance(polys, bounds, obstacles, counts):  # pragma: no cover - compiled
    """Exact signed distance of each convex polygon ``polys[F, n, 2]`` to the map edge ``bounds = (x0, y0, x1,
    y1)`` and the nearest obstacle ``obstacles[M, V, 2]`` (the first ``counts[m]`` vertices): ``out[F]``, negative
    (minus the penetration depth) where it overlaps one or has a vertex outside the map.

    :meth:`stack.core.world.FootprintChecker.polygon_clearance`, which the loop asks of every tick of every run: as
    numpy expressions over obstacle groups it was an eighth of a Monte Carlo run's time (measured).
    """
    x0, y0, x1, y1 = bounds[0], bounds[1], bounds[2], bounds[3]
    nv = polys.shape[1]
    out = np.empty(polys.shape[0])
    for f in range(polys.shape[0]):
        poly = polys[f]
        d = np.inf
        for k in range(nv):
            px, py = poly[k, 0], poly[k, 1]
            d = min(d, min(min(px - x0, x1 - px), min(py - y0, y1 - py)))
        for m in range(obstacles.shape[0]):
            obstacle, n = obstacles[m], counts[m]
            gap = separation_of(poly, nv, obstacle, n)
            if gap > 0.0:
                gap = min(_vertex_edge_distance(poly, nv, obstacle, n), _vertex_edge_distance(obstacle, n, poly, nv))
            d = min(d, gap)
        out[f] = d
    return out


@njit(cache=True)
def _point_gap(ax, ay, c, s, ahead, behind, half_width, px, py, eps):  # pragma: no cover - compiled
    """One body's smooth point gap (:func:`stack.core.footprint.body_point_gaps`) about its axle ``(ax, ay)`` and
    heading ``(cos, sin)``."""
    dx, dy = px - ax, py - ay
    along = c * dx + s * dy - 0.5 * (ahead - behind)
    across = c * dy - s * dx
    qx = math.sqrt(along * along + eps * eps) - 0.5 * (ahead + behind)
    qy = math.sqrt(across * across + eps * eps) - half_width
    ox = 0.5 * (qx + math.sqrt(qx * qx + eps * eps))
    oy = 0.5 * (qy + math.sqrt(qy * qy + eps * eps))
    return math.sqrt(ox * ox + oy * oy) - 2.2 * eps


@njit(cache=True)
def point_gaps_into(x, discs, hitch_offset, trailer_wheelbase, extents, eps, out):  # pragma: no cover - compiled
    """:func:`stack.core.footprint.body_point_gaps` of each state ``x[T, 4]`` to the centres of its discs
    ``discs[T, S, 3]``, less the discs' reach: ``out[T, 2, S]`` (car, trailer). ``extents[2, 3]`` are the bodies'
    ``(ahead, behind, half width)``."""
    for t in range(x.shape[0]):
        c1, s1 = math.cos(x[t, 2]), math.sin(x[t, 2])
        c2, s2 = math.cos(x[t, 3]), math.sin(x[t, 3])
        tx, ty = trailer_axle_of(x[t, 0], x[t, 1], x[t, 2], x[t, 3], hitch_offset, trailer_wheelbase)
        for j in range(discs.shape[1]):
            px, py, reach = discs[t, j, 0], discs[t, j, 1], discs[t, j, 2]
            out[t, 0, j] = _point_gap(x[t, 0], x[t, 1], c1, s1, extents[0, 0], extents[0, 1], extents[0, 2], px, py,
                                      eps) - reach
            out[t, 1, j] = _point_gap(tx, ty, c2, s2, extents[1, 0], extents[1, 1], extents[1, 2], px, py,
                                      eps) - reach
