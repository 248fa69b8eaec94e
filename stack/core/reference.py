"""A time-indexed reference built from a plan, sampled for controllers and compared against in metrics."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stack.core.angles import wrap_angle
from stack.core.kinematics import trailer_axle
from stack.core.plan import cusp_samples, gears_of, leg_gears
from stack.core.vehicle import VehicleParams


@dataclass(frozen=True, slots=True)
class Reference:
    """Planned states and inputs against time; beyond the last sample the final state holds at rest."""

    t: np.ndarray
    """``[N]`` sample times [s], uniformly spaced (from 0, or from when a replan adopted it)."""
    x: np.ndarray
    """``[N, 4]`` planned car states (x_r, y_r, psi1, psi2), yaw angles unwrapped."""
    u: np.ndarray
    """``[N, 2]`` planned inputs (v_r, delta_f), held from t[k] to t[k+1]."""
    trailer_xy: np.ndarray
    """``[N, 2]`` planned trailer axle positions."""
    initial_steer: float
    """The steering actuator's angle at the start [rad] (the plan's; ``u[0, 1]`` for a search path)."""
    segment_legs: np.ndarray
    """``[N - 1]`` the leg each segment ``x[k] -> x[k + 1]`` belongs to: legs are counted from 0 at each change of
    gear (:func:`stack.core.plan.gears_of`); a segment at rest belongs to the leg before it."""
    leg_gears: np.ndarray
    """``[L]`` each leg's gear (+1 forward, -1 reverse); one leg of gear 0 for a reference at rest."""
    cusps: np.ndarray
    """``[C]`` the times [s] at which the rig arrives at each change of gear."""
    cusp_xy: np.ndarray
    """``[C, 2]`` the trailer axle's planned position at each change of gear."""
    lengths: tuple[float, float] = (0.0, 0.0)
    """The hitch offset and trailer wheelbase the plan was made with [m]: where its trailer axle is meant to be."""

    @staticmethod
    def from_samples(t: np.ndarray, x: np.ndarray, u: np.ndarray, p: VehicleParams,
                     initial_steer: float | None = None) -> "Reference":
        """Build from a plan's arrays; unwraps the yaw angles so interpolation is continuous."""
        x = np.array(x, dtype=float)
        x[:, 2:] = np.unwrap(x[:, 2:], axis=0)
        t, u, trailer_xy = np.asarray(t, dtype=float), np.asarray(u, dtype=float), trailer_axle(x, p)
        # Legs and cusps are read every tick (the tracker's clock, the errors against the leg driven): found once.
        gear = gears_of(u[:-1, 0])
        moving = np.flatnonzero(gear != 0)
        change = np.zeros(len(gear), dtype=int)
        change[moving[1:][gear[moving[1:]] != gear[moving[:-1]]]] = 1  # the first segment driven in a new gear
        cusp = cusp_samples(gear)
        arrays = (t, x, u, trailer_xy)
        legs = (np.cumsum(change), leg_gears(gear), t[cusp], trailer_xy[cusp].reshape(-1, 2))
        for a in arrays + legs:
            a.setflags(write=False)
        steer = float(u[0, 1]) if initial_steer is None else float(initial_steer)
        return Reference(*arrays, steer, *legs, (float(p.hitch_offset), float(p.trailer_wheelbase)))

    @staticmethod
    def of_plan(plan, p: VehicleParams, t0: float = 0.0) -> "Reference":
        """The reference of a :class:`stack.core.plan.Plan` (its actuator start included), its times from ``t0``."""
        return Reference.from_samples(np.asarray(plan.t) + t0, plan.x, plan.u, p, plan.initial_steer)

    @property
    def duration(self) -> float:
        """Time of the last sample [s]."""
        return float(self.t[-1])

    @property
    def dt(self) -> float:
        """Sampling period [s]."""
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 1.0

    def state_at(self, times: np.ndarray) -> np.ndarray:
        """Linearly interpolated states ``[..., 4]`` at ``times``, clamped to the ends."""
        times = np.clip(np.asarray(times, dtype=float), self.t[0], self.t[-1])
        return np.stack([np.interp(times, self.t, self.x[:, i]) for i in range(4)], axis=-1)

    def input_at(self, times: np.ndarray) -> np.ndarray:
        """Planned inputs ``[..., 2]`` at ``times`` (zero-order hold; zero speed after the end)."""
        times = np.asarray(times, dtype=float)
        k = np.clip(np.floor((times - self.t[0]) / self.dt + 1e-9).astype(int), 0, len(self.t) - 1)
        u = self.u[k].copy()
        u[..., 0] = np.where(times >= self.t[-1], 0.0, u[..., 0])
        return u

    def window(self, t0: float, n: int, dt: float, until: float = np.inf) -> tuple[np.ndarray, np.ndarray]:
        """States ``[n + 1, 4]`` and inputs ``[n, 2]`` at ``t0 + k dt``: the reference over a horizon.

        Beyond ``until`` the window holds the state there at rest (a tracker that has not reached a cusp yet).
        """
        times = t0 + dt * np.arange(n + 1)
        x, u = self.state_at(np.minimum(times, until)), self.input_at(np.minimum(times[:-1], until))
        u[times[:-1] >= until - 1e-9, 0] = 0.0
        return x, u


CUSP_REACH = 1.0
"""A rig counts as having left a leg for the next within this distance [m] of the cusp between them, or once it is
nearer the next leg than the rest of its own."""


def next_leg(ref: Reference, leg: int, speed: float, threshold: float, trailer_xy: np.ndarray) -> int:
    """The leg the rig is on after driving at ``speed`` (the delivered rear speed) while on ``leg`` with its trailer
    axle at ``trailer_xy``: the next one once it moves faster than ``threshold`` [m/s] in the next leg's gear, near
    the cusp (:data:`CUSP_REACH`) or nearer the next leg than its own (a rig released from a cusp it never reached);
    a tracker nudging backwards at the start is still on the first leg."""
    gears = ref.leg_gears
    if leg + 1 >= len(gears) or abs(speed) <= threshold or np.sign(speed) != gears[leg + 1]:
        return leg
    xy = np.asarray(trailer_xy, dtype=float)
    if np.hypot(*(xy - ref.cusp_xy[leg])) <= CUSP_REACH:
        return leg + 1
    return leg + 1 if _leg_distance(ref, xy, leg + 1) < _leg_distance(ref, xy, leg) else leg


def _segment_offsets(ref: Reference, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For points ``pts[M, 2]`` and every segment of the planned trailer path: the fraction ``s[M, S]`` along it of
    the nearest point, and the offset ``[M, S, 2]`` from there to the point."""
    a, b = ref.trailer_xy[:-1], ref.trailer_xy[1:]
    d = b - a
    rel = pts[:, None, :] - a[None]  # [M, S, 2]
    s = np.clip(np.sum(rel * d[None], axis=-1) / np.maximum(np.sum(d * d, axis=1), 1e-12), 0.0, 1.0)
    return s, rel - s[..., None] * d[None]


def _leg_distance(ref: Reference, xy: np.ndarray, leg: int) -> float:
    """Distance [m] from ``xy`` to the trailer path of ``leg``."""
    mask = ref.segment_legs == leg
    if not mask.any():
        return np.inf
    _, off = _segment_offsets(ref, xy[None])
    return float(np.min(np.hypot(off[0, mask, 0], off[0, mask, 1])))


def legs_driven(ref: Reference, speed: np.ndarray, threshold: float, trailer_xy: np.ndarray) -> np.ndarray:
    """``[N]`` the leg of each tick of a run whose delivered rear speeds were ``speed[N]`` with the trailer axle at
    ``trailer_xy[N, 2]`` (:func:`next_leg`)."""
    out, leg = np.empty(len(speed), dtype=int), 0
    for i, v in enumerate(np.asarray(speed, dtype=float)):
        leg = next_leg(ref, leg, v, threshold, trailer_xy[i])
        out[i] = leg
    return out


def tracking_errors(ref: Reference, x: np.ndarray, p: VehicleParams,
                    legs: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Signed trailer cross-track error [m] (left of the planned path positive) and trailer yaw error [rad].

    Errors are to the nearest point of the planned trailer path (a polyline), not to the time-indexed
    sample, so a run that lags behind the plan but stays on the path has no cross-track error. With ``legs``
    (one per row of ``x``, :func:`legs_driven`), only the segments of that leg count: an out-and-back plan
    passes the same ground twice, and the rig is measured against the leg it drives.
    """
    x = np.atleast_2d(x)
    pts = trailer_axle(x, p)
    if len(ref.t) < 2:
        off = pts - ref.trailer_xy[0]
        return np.hypot(off[:, 0], off[:, 1]), wrap_angle(x[:, 3] - ref.x[0, 3])
    s, off_all = _segment_offsets(ref, pts)
    dist2 = np.sum(off_all**2, axis=-1)
    if legs is not None:
        dist2 = np.where(ref.segment_legs[None, :] == np.asarray(legs).reshape(-1, 1), dist2, np.inf)
    j = np.argmin(dist2, axis=1)
    m = np.arange(len(pts))
    s_j, off = s[m, j], off_all[m, j]
    psi_ref = ref.x[j, 3] + s_j * (ref.x[j + 1, 3] - ref.x[j, 3])
    # The side comes from the planned heading, which stays defined where the plan rests (d = 0).
    side = np.sign(np.cos(psi_ref) * off[:, 1] - np.sin(psi_ref) * off[:, 0])
    return side * np.hypot(off[:, 0], off[:, 1]), wrap_angle(x[:, 3] - psi_ref)
