"""Lengths of the shortest paths of bounded curvature to a goal pose, from OMPL: Dubins (one direction of travel)
and Reeds-Shepp (forward and reverse), the search's pose estimates.

With reverse gear only, the trailer's remaining travel is at least the reverse Dubins length of its axle's pose
at its smallest turning radius (a lower bound); with both gears it may pull forward, stop and reverse, and the
search uses the Reeds-Shepp length at its goal connections' wider radius (an estimate, not a bound:
:func:`stack.planning.heuristic.build_heuristic` says why). OMPL's ``DubinsStateSpace`` and ``ReedsSheppStateSpace`` are the reference
implementations of the 6 and 48 words; a length takes about 5 us here, against 40 us per pose for the
vectorised numpy Dubins on a node's few children (measured), so the search calls OMPL per child.
"""

from __future__ import annotations

import numpy as np
from ompl import base


class CurveLength:
    """Shortest-path lengths at one turning radius (one per search: it reuses its OMPL states)."""

    def __init__(self, radius: float, both_directions: bool) -> None:
        self.radius = radius
        self.both_directions = both_directions
        self._space = base.ReedsSheppStateSpace(radius) if both_directions else base.DubinsStateSpace(radius, False)
        self._a, self._b = self._space.allocState(), self._space.allocState()

    @staticmethod
    def _set(state, x: float, y: float, yaw: float) -> None:
        state.setX(x)
        state.setY(y)
        state.setYaw(yaw)

    def length(self, x: float, y: float, yaw: float, goal) -> float:
        """:meth:`lengths` of one pose, on floats (the goal connection asks one pose at a time)."""
        self._set(self._a, x, y, yaw)
        self._set(self._b, float(goal[0]), float(goal[1]), float(goal[2]))
        return self._space.distance(self._a, self._b)

    def lengths(self, x: np.ndarray, y: np.ndarray, yaw: np.ndarray, goal) -> np.ndarray:
        """Lengths [m] from each pose ``(x[...], y[...], yaw[...])`` to ``goal = (x, y, yaw)``; a Dubins path
        drives forward along the headings given."""
        self._set(self._b, float(goal[0]), float(goal[1]), float(goal[2]))
        a, b, distance = self._a, self._b, self._space.distance
        set_x, set_y, set_yaw = a.setX, a.setY, a.setYaw
        out = []
        for px, py, pyaw in zip(np.ravel(x).tolist(), np.ravel(y).tolist(), np.ravel(yaw).tolist()):
            set_x(px)
            set_y(py)
            set_yaw(pyaw)
            out.append(distance(a, b))
        return np.array(out, dtype=float).reshape(np.shape(x))
