"""Moving obstacles: a convex outline driven along a timed trajectory, and the rig's exact distance to them.

A trajectory is a list of timed poses, interpolated linearly (the yaw along its unwrapped sequence, so a turn
through +-180 degrees does not spin the other way round); before its first time an obstacle stands at its
first pose, after its last time at its last pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stack.core.footprint import body_polygons
from stack.core.geometry import counter_clockwise, signed_distance
from stack.core.vehicle import VehicleParams


DISC_EXCESS = 0.1
"""How far [m] a moving obstacle's disc cover may reach beyond its outline's long sides (a car's three discs
reached 0.27 m beyond its sides, which left a rig waiting at the edge of a lane no room; measured)."""


@dataclass(frozen=True, slots=True)
class MovingObstacle:
    """One moving obstacle: its outline in its own frame and where that frame is over time."""

    name: str
    """What it is called in outcomes, logs and plots."""
    outline: np.ndarray
    """``[n, 2]`` convex outline in its own frame, counter-clockwise [m]."""
    t: np.ndarray
    """``[K]`` trajectory times, strictly increasing [s]."""
    pose: np.ndarray
    """``[K, 3]`` (x, y, yaw) of its frame at those times [m, m, rad], yaw unwrapped."""

    @staticmethod
    def build(name: str, outline, trajectory) -> "MovingObstacle":
        """From an outline ``[n, 2]`` and rows ``(t, x, y, yaw)`` (yaw in radians); freezes the arrays."""
        traj = np.array(trajectory, dtype=float).reshape(-1, 4)
        pose = traj[:, 1:].copy()
        pose[:, 2] = np.unwrap(pose[:, 2])
        arrays = (counter_clockwise(np.asarray(outline, dtype=float)), traj[:, 0].copy(), pose)
        for a in arrays:
            a.setflags(write=False)
        return MovingObstacle(name, *arrays)

    def pose_at(self, times) -> np.ndarray:
        """``[..., 3]`` the frame's (x, y, yaw) at ``times`` (held before the first and after the last time)."""
        times = np.asarray(times, dtype=float)
        return np.stack([np.interp(times, self.t, self.pose[:, i]) for i in range(3)], axis=-1)

    def velocity_at(self, time: float) -> np.ndarray:
        """``[3]`` the rates of (x, y, yaw) at ``time`` (those of the segment it is on; zero outside the trajectory)."""
        if len(self.t) < 2 or time < self.t[0] or time >= self.t[-1]:
            return np.zeros(3)
        k = int(np.searchsorted(self.t, time, side="right")) - 1
        return (self.pose[k + 1] - self.pose[k]) / (self.t[k + 1] - self.t[k])

    def polygon_at(self, times) -> np.ndarray:
        """``[..., n, 2]`` the outline in the world at ``times``."""
        return place(self.outline, self.pose_at(times))

    def discs(self, excess: float = DISC_EXCESS) -> tuple[np.ndarray, np.ndarray]:
        """A cover of the outline by discs along its longer side: centres ``[m, 2]`` in its own frame and radii
        ``[m]``. The discs of its bounding box in its own frame, so every point of the outline lies in one; as
        many as it takes for them to reach at most ``excess`` [m] beyond the box's long sides."""
        lo, hi = self.outline.min(axis=0), self.outline.max(axis=0)
        size, mid = hi - lo, 0.5 * (lo + hi)
        long_axis = int(np.argmax(size))
        half_width = 0.5 * size[1 - long_axis]
        longest_step = 2.0 * math.sqrt((half_width + excess) ** 2 - half_width ** 2)
        n = max(1, math.ceil(size[long_axis] / longest_step - 1e-9))
        step = size[long_axis] / n
        centres = np.tile(mid, (n, 1))
        centres[:, long_axis] = lo[long_axis] + step * (np.arange(n) + 0.5)
        radius = math.hypot(0.5 * step, 0.5 * size[1 - long_axis])
        return centres, np.full(n, radius)


def place(outline: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """``[..., n, 2]``: points ``outline[n, 2]`` of a frame at poses ``pose[..., 3]``."""
    c, s = np.cos(pose[..., 2])[..., None], np.sin(pose[..., 2])[..., None]
    x, y = outline[:, 0], outline[:, 1]
    return np.stack((pose[..., 0:1] + c * x - s * y, pose[..., 1:2] + s * x + c * y), axis=-1)


def moving_clearances(x: np.ndarray, params: VehicleParams, obstacles: tuple[MovingObstacle, ...],
                      time: float) -> np.ndarray:
    """``[M]`` the exact distance from either body of the rig at state ``x[4]`` to each obstacle at ``time`` [m]
    (negative: the depth of an overlap)."""
    bodies = body_polygons(np.asarray(x, dtype=float), params)  # [2, 4, 2]
    out = np.empty(len(obstacles))
    for i, o in enumerate(obstacles):
        out[i] = float(signed_distance(bodies, o.polygon_at(time)[None]).min())
    return out


def touched(x: np.ndarray, params: VehicleParams, static_obstacles, moving: tuple[MovingObstacle, ...],
            moving_distances: np.ndarray) -> str:
    """What a colliding rig at state ``x[4]`` touches: the nearest moving obstacle's name when it overlaps one
    (``moving_distances[M]`` from :func:`moving_clearances`), else the static obstacle (polygons
    ``static_obstacles``) it overlaps most, as ``map.obstacles[i]``, else 'the map edge'."""
    if moving_distances.size and moving_distances.min() < 0.0:
        return moving[int(np.argmin(moving_distances))].name
    bodies = body_polygons(np.asarray(x, dtype=float), params)
    depth = [float(signed_distance(bodies, o[None]).min()) for o in static_obstacles]
    return f"map.obstacles[{int(np.argmin(depth))}]" if depth else "the map edge"
