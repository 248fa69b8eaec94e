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
from stack.core.vehicle import VehicleParams
from stack.safety.rollouts import HeldPath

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
    d = np.diff(states[:, :2], axis=0)
    s = np.concatenate(([0.0], np.cumsum(np.hypot(d[:, 0], d[:, 1]))))
    # Only as far as the cut (a tracker's prediction runs seconds beyond it).
    last = min(int(np.searchsorted(s, distance)) + 1, len(states))
    s, part = s[:last], states[:last].copy()
    # Yaws unwrapped first, so that interpolating across +-pi does not swing through zero.
    part[1:, 2:] = part[0, 2:] + np.cumsum(wrap_angle(np.diff(part[:, 2:], axis=0)), axis=0)
    end = min(distance, float(s[-1]))
    if end <= 0.0:
        return part[:1], np.zeros(1)
    n = max(int(math.ceil(end / SPACING)), 1)
    at = np.arange(n + 1) * (end / n)
    keep = np.concatenate(([True], np.diff(s) > 0.0))  # interp needs increasing abscissae
    return np.stack([np.interp(at, s[keep], part[keep, i]) for i in range(4)], axis=1), at


def held(path: HeldPath, x: np.ndarray, u: np.ndarray, distance: float) -> tuple[np.ndarray, np.ndarray]:
    """The rig from ``x[4]`` with the command ``u = (v, steer)`` held on the wheels for ``distance`` of rear-axle
    travel, at most :data:`SPACING` apart (``path``: the rig's held-path rollout): ``(states[M, 4], travel[M])``,
    ``x`` included."""
    if distance <= 0.0:
        return np.asarray(x, dtype=float)[None], np.zeros(1)
    steps = max(int(math.ceil(distance / SPACING)), 1)
    # The rear axle moves at |v|: at unit speed the sample time is the spacing, whatever the speed is.
    direction, ds = (1.0 if u[0] >= 0.0 else -1.0), distance / steps
    states = [np.asarray(x, dtype=float)[None]]
    while sum(len(s) for s in states) < steps + 1:
        states.append(path(states[-1][-1], direction, float(u[1]), ds)[1:])
    return np.concatenate(states)[:steps + 1], np.arange(steps + 1) * ds


def speed_within(distance: float, period: float, deceleration: float) -> float:
    """The highest speed from which the rig stops within ``distance`` [m] (:func:`stopping_distance` inverted)."""
    if distance <= 0.0:
        return 0.0
    return deceleration * (math.sqrt(period * period + 2.0 * distance / deceleration) - period)


def displacement(a: np.ndarray, b: np.ndarray, p: VehicleParams) -> np.ndarray:
    """How far any point of either body (``p``'s outlines) may move between the states ``a[..., 4]`` and
    ``b[..., 4]`` (broadcast), at most: a rigid body's reference point's move plus its reach times its turn (the
    car about its rear axle, the trailer about the hitch point)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    turn = np.abs(wrap_angle(b[..., 2:] - a[..., 2:]))
    car = np.hypot(b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]) + turn[..., 0] * car_reach(p)
    hx = b[..., 0] - a[..., 0] - p.hitch_offset * (np.cos(b[..., 2]) - np.cos(a[..., 2]))
    hy = b[..., 1] - a[..., 1] - p.hitch_offset * (np.sin(b[..., 2]) - np.sin(a[..., 2]))
    return np.maximum(car, np.hypot(hx, hy) + turn[..., 1] * trailer_reach(p))


def car_reach(p: VehicleParams) -> float:
    """The car's farthest outline point from its rear axle [m]."""
    return math.hypot(max(p.wheelbase + p.front_overhang, p.rear_overhang), 0.5 * p.width)


def trailer_reach(p: VehicleParams) -> float:
    """The trailer's farthest outline point from the hitch [m]."""
    return math.hypot(max(abs(p.trailer_wheelbase - p.trailer_front), p.trailer_wheelbase + p.trailer_rear),
                      0.5 * p.trailer_width)
