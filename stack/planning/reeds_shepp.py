"""Shortest forward-and-reverse paths of bounded curvature (Reeds-Shepp), from OMPL.

With both gears the trailer may pull forward, stop and reverse, so the reverse-only Dubins length is no
longer a bound on what remains: the Reeds-Shepp length of the trailer axle's pose at its smallest turning
radius is. OMPL's ``ReedsSheppStateSpace`` is the reference implementation of the 48 words; it computes a
length in about 6 us here, so the search calls it per child rather than through a lookup table.
"""

from __future__ import annotations


import numpy as np


class ReedsShepp:
    """Reeds-Shepp lengths at one turning radius (one per search: it reuses its OMPL states)."""

    def __init__(self, radius: float) -> None:
        from ompl import base  # imported here: only searches with the forward gear need OMPL

        self.radius = radius
        self._space = base.ReedsSheppStateSpace(radius)
        self._a, self._b, self._s = (self._space.allocState() for _ in range(3))

    def _set(self, state, pose) -> None:
        state.setX(float(pose[0]))
        state.setY(float(pose[1]))
        state.setYaw(float(pose[2]))

    def length(self, start, goal) -> float:
        """Length [m] of the shortest path from pose ``start`` (x, y, yaw) to ``goal``."""
        self._set(self._a, start)
        self._set(self._b, goal)
        return self._space.distance(self._a, self._b)

    def lengths(self, x: np.ndarray, y: np.ndarray, yaw: np.ndarray, goal) -> np.ndarray:
        """Lengths [m] from each pose ``(x[...], y[...], yaw[...])`` to ``goal``."""
        self._set(self._b, goal)
        out = np.empty(np.shape(x))
        flat = out.reshape(-1)
        for i, (px, py, pyaw) in enumerate(zip(np.ravel(x), np.ravel(y), np.ravel(yaw))):
            self._set(self._a, (px, py, pyaw))
            flat[i] = self._space.distance(self._a, self._b)
        return out
