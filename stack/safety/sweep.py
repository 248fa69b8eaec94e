"""The states the rig would pass through if it took a command and then stopped: the safety layer's sweep.

Two paths lead there, and the layer checks both: the tracker's prediction (where the tracker means to go, its
steering included) and the command held (where the rig goes if the tracker's later commands never come, as
Nav2's collision monitor projects the commanded velocity). Each is cut at the same travel of the car's rear
axle, the speed command's own measure.
"""

from __future__ import annotations

import math

import numpy as np

from stack.core.angles import wrap_angle
from stack.core.rig import hold_rollout
from stack.core.vehicle import VehicleParams

SPACING = 0.05
"""[m] The sweep's samples are at most this far apart along the car's rear axle: a body turns too little between
two of them to hide a corner's closest approach by more than a millimetre."""


def stopping_distance(speed: float, period: float, deceleration: float) -> float:
    """How far the rig travels [m] at ``speed`` for one more ``period`` (the tick it has been commanded) and then
    ramped down to a standstill at ``deceleration``."""
    v = abs(speed)
    return v * period + v * v / (2.0 * deceleration)


def along(states: np.ndarray, distance: float) -> tuple[np.ndarray, np.ndarray]:
    """``states[N, 4]`` (a path from its first state) cut at ``distance`` of rear-axle travel and resampled at most
    :data:`SPACING` apart: ``(states[M, 4], travel[M])``, the first state included."""
    steps = np.linalg.norm(np.diff(states[:, :2], axis=0), axis=1)
    s = np.concatenate(([0.0], np.cumsum(steps)))
    end = min(distance, float(s[-1]))
    # Yaws unwrapped first, so that interpolating across +-pi does not swing through zero.
    unwrapped = states.copy()
    unwrapped[:, 2:] = states[0, 2:] + np.cumsum(np.vstack((np.zeros((1, 2)),
                                                            wrap_angle(np.diff(states[:, 2:], axis=0)))), axis=0)
    if end <= 0.0:
        return unwrapped[:1], np.zeros(1)
    at = np.linspace(0.0, end, max(int(math.ceil(end / SPACING)), 1) + 1)
    keep = np.concatenate(([True], steps > 0.0))  # interp needs increasing abscissae
    return np.stack([np.interp(at, s[keep], unwrapped[keep, i]) for i in range(4)], axis=1), at


def held(x: np.ndarray, u: np.ndarray, distance: float, p: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """The rig from ``x[4]`` with the command ``u = (v, steer)`` held on the wheels for ``distance`` of rear-axle
    travel, at most :data:`SPACING` apart: ``(states[M, 4], travel[M])``, ``x`` included."""
    if distance <= 0.0:
        return np.asarray(x, dtype=float)[None], np.zeros(1)
    steps = max(int(math.ceil(distance / SPACING)), 1)
    # The rear axle moves at |v|: at unit speed the sample time is the spacing, whatever the speed is.
    direction = 1.0 if u[0] >= 0.0 else -1.0
    states = hold_rollout(np.asarray(x, dtype=float), np.array([direction, float(u[1])]), distance / steps, steps, p)
    return states, np.linspace(0.0, distance, steps + 1)


def speed_within(distance: float, period: float, deceleration: float) -> float:
    """The highest speed from which the rig stops within ``distance`` [m] (:func:`stopping_distance` inverted)."""
    if distance <= 0.0:
        return 0.0
    return deceleration * (math.sqrt(period * period + 2.0 * distance / deceleration) - period)
