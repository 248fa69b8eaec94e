"""Shortest forward paths of bounded curvature (Dubins) as words with their segments, for the trailer's goal
connection (OMPL's Dubins, the search's pose bound in :mod:`~stack.planning.curve_length`, gives lengths only).

Reverse travel of the trailer from A to B is forward travel from A to B with both headings turned by
pi, so one implementation serves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class DubinsPath:
    """Three segments: kinds in 'L', 'S', 'R' and lengths [m]."""

    kinds: str
    """Segment kinds, e.g. 'LSR'."""
    lengths: tuple[float, float, float]
    """Segment lengths [m]."""
    radius: float
    """Turning radius [m]."""

    @property
    def length(self) -> float:
        """Total length [m]."""
        return sum(self.lengths)

    def curvature(self, s: float) -> float:
        """Signed curvature at arc length ``s`` (left positive)."""
        acc = 0.0
        for kind, seg in zip(self.kinds, self.lengths):
            acc += seg
            if s < acc:
                return {"L": 1.0, "S": 0.0, "R": -1.0}[kind] / self.radius
        return {"L": 1.0, "S": 0.0, "R": -1.0}[self.kinds[-1]] / self.radius


def _mod2pi(a: float) -> float:
    return a % (2.0 * math.pi)


def _words(alpha: float, beta: float, d: float):
    sa, sb, ca, cb = math.sin(alpha), math.sin(beta), math.cos(alpha), math.cos(beta)
    cab = math.cos(alpha - beta)
    out = []
    p2 = 2 + d * d - 2 * cab + 2 * d * (sa - sb)
    if p2 >= 0:
        t = math.atan2(cb - ca, d + sa - sb)
        out.append(("LSL", _mod2pi(-alpha + t), math.sqrt(p2), _mod2pi(beta - t)))
    p2 = 2 + d * d - 2 * cab + 2 * d * (sb - sa)
    if p2 >= 0:
        t = math.atan2(ca - cb, d - sa + sb)
        out.append(("RSR", _mod2pi(alpha - t), math.sqrt(p2), _mod2pi(-beta + t)))
    p2 = -2 + d * d + 2 * cab + 2 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        t = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out.append(("LSR", _mod2pi(-alpha + t), p, _mod2pi(-_mod2pi(beta) + t)))
    p2 = d * d - 2 + 2 * cab - 2 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        t = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out.append(("RSL", _mod2pi(alpha - t), p, _mod2pi(beta - t)))
    tmp = (6.0 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8.0
    if abs(tmp) <= 1:
        p = _mod2pi(2 * math.pi - math.acos(tmp))
        t = _mod2pi(alpha - math.atan2(ca - cb, d - sa + sb) + p / 2.0)
        out.append(("RLR", t, p, _mod2pi(alpha - beta - t + p)))
    tmp = (6.0 - d * d + 2 * cab + 2 * d * (sb - sa)) / 8.0
    if abs(tmp) <= 1:
        p = _mod2pi(2 * math.pi - math.acos(tmp))
        t = _mod2pi(-alpha - math.atan2(ca - cb, d + sa - sb) + p / 2.0)
        out.append(("LRL", t, p, _mod2pi(_mod2pi(beta) - alpha - t + p)))
    return out


def dubins_paths(start: tuple[float, float, float], goal: tuple[float, float, float], radius: float):
    """All Dubins words joining the poses, shortest first."""
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    d = math.hypot(dx, dy) / radius
    th = math.atan2(dy, dx) if d > 0 else start[2]  # coincident poses: measure from the start heading
    alpha, beta = _mod2pi(start[2] - th), _mod2pi(goal[2] - th)
    paths = [DubinsPath(w, (a * radius, b * radius, c * radius), radius) for w, a, b, c in _words(alpha, beta, d)]
    return sorted(paths, key=lambda q: q.length)
