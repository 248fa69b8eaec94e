"""What the tracker expects of the moving obstacles over its horizon: their disc covers at future times.

Each obstacle is covered by discs (:meth:`stack.core.moving.MovingObstacle.discs`); a prediction gives every disc's
centre and its radius grown by the clearance the rig keeps, at the stage times of the horizon. 'exact' reads the
scenario's trajectories, a perfect prediction. 'constant_velocity' sees only what a sensor would, each obstacle's
pose now and one control period ago, and extrapolates that motion, so a pedestrian who stops or turns surprises it.
"""

from __future__ import annotations

import numpy as np

from stack.core.footprint import POINT_GAP_SMOOTHING, body_extents
from stack.core.footprint_kernels import point_gaps_into
from stack.core.moving import MovingObstacle, place
from stack.core.vehicle import VehicleParams

PREDICTIONS = ("exact", "constant_velocity")
NEAREST_PER_BODY = 2
"""Disc slots per body and stage of the tracker's problem: each body's row keeps clear of the predicted discs
nearest to it at the guess (:func:`nearest_discs`), whatever the obstacles' count, so every moving scenario shares
one problem and its compiled code. Two, not all: the rows' cost grows with the slots (with every disc of a passing
car the solve took twice as long as without it; with two, 1.0-1.3 times, bench/nmpc_moving.py), and a disc beyond the
second nearest at the guess is a cover spacing further, where the soft-min gives it a weight of exp(-sharpness x
spacing) anyway."""
FAR = 1e6
"""Where spare slots are [m]: the soft-min's weight of a gap this large is exactly zero in floating point."""


class MovingPrediction:
    """Predicted obstacle discs ``(x, y, radius + clearance)`` at given times, all obstacles' discs in one list."""

    def __init__(self, obstacles: tuple[MovingObstacle, ...], mode: str, clearance: float, period: float) -> None:
        """``period``: how long before now the constant-velocity predictor's second observation was taken [s]."""
        if mode not in PREDICTIONS:
            raise ValueError(f"unknown prediction {mode!r}; expected one of {', '.join(PREDICTIONS)}")
        self.obstacles, self.mode, self.period = obstacles, mode, period
        covers = [o.discs() for o in obstacles]
        self._centres = [c for c, _ in covers]
        self._owner = np.concatenate([np.full(len(r), i) for i, (_, r) in enumerate(covers)]) if covers \
            else np.zeros(0, dtype=int)
        self.reach = np.concatenate([r for _, r in covers]) + clearance if covers else np.zeros(0)
        """``[S]`` each disc's radius plus the clearance [m]."""

    def discs(self, now: float, times: np.ndarray) -> np.ndarray:
        """``[T, S, 3]`` every disc's predicted centre and reach at ``times[T]``, predicted at time ``now``."""
        times = np.asarray(times, dtype=float)
        out = np.zeros((len(times), len(self.reach), 3))
        start = 0
        for o, centres in zip(self.obstacles, self._centres):
            pose = o.pose_at(times) if self.mode == "exact" else self._extrapolated(o, now, times)
            out[:, start:start + len(centres), :2] = place(centres, pose)
            start += len(centres)
        out[:, :, 2] = self.reach
        return out

    def _extrapolated(self, o: MovingObstacle, now: float, times: np.ndarray) -> np.ndarray:
        """Poses at ``times`` from the pose at ``now`` and the rate seen since ``now - period``."""
        seen, before = o.pose_at(now), o.pose_at(now - self.period)
        rate = (seen - before) / self.period
        return seen + (times - now)[:, None] * rate


def gaps_to_moving(states: np.ndarray, discs: np.ndarray, vehicle: VehicleParams) -> np.ndarray:
    """``[T, 2, S]`` the gap between each body (car, trailer) at ``states[T, 4]`` and each predicted obstacle disc
    ``discs[T, S, 3]``: the body's smooth distance to the disc's centre (:func:`stack.core.footprint.body_point_gaps`,
    the form the tracker's rows use) minus the disc's reach [m].

    In one compiled loop (:func:`stack.core.footprint_kernels.point_gaps_into`): the tracker asks it twice a step,
    and as numpy expressions on these small arrays it took 0.2-0.3 ms of a 1 ms real-time iteration (measured)."""
    x = np.ascontiguousarray(states, dtype=float)
    d = np.ascontiguousarray(discs, dtype=float)
    out = np.empty((x.shape[0], 2, d.shape[1]))
    point_gaps_into(x, d, vehicle.hitch_offset, vehicle.trailer_wheelbase, np.stack(body_extents(vehicle)),
                    POINT_GAP_SMOOTHING, out)
    return out


def slots_for(moving: tuple[MovingObstacle, ...]) -> int:
    """The tracker problem's disc slots per body for these obstacles (0 without any)."""
    return NEAREST_PER_BODY if moving else 0


def nearest_discs(gaps: np.ndarray, discs: np.ndarray, count: int = NEAREST_PER_BODY) -> tuple[np.ndarray, np.ndarray]:
    """For each stage and body the ``count`` discs of ``discs[T, S, 3]`` with the smallest ``gaps[T, 2, S]``
    (:func:`gaps_to_moving`): ``([T, 2, count, 3]`` those discs, ``[T, 2, count]`` their gaps``)``, padded with discs
    :data:`FAR` away (and gaps of :data:`FAR`) when there are fewer. The array form of the selection the tracker
    makes each step in a compiled loop (:func:`stack.control.moving_kernel.nearest_joined_into`)."""
    n_t, _, n_s = gaps.shape
    kept, kept_gaps = np.zeros((n_t, 2, count, 3)), np.full((n_t, 2, count), FAR)
    kept[..., :2] = FAR
    n = min(count, n_s)
    if n == 0:
        return kept, kept_gaps
    order = np.argpartition(gaps, n - 1, axis=-1)[..., :n] if n_s > n else \
        np.broadcast_to(np.arange(n_s), (n_t, 2, n_s))
    kept[:, :, :n] = discs[np.arange(n_t)[:, None, None], order]
    kept_gaps[:, :, :n] = np.take_along_axis(gaps, order, axis=-1)
    return kept, kept_gaps
