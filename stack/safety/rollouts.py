"""The safety layer's rollouts of the one rig model: one CasADi call each, through its buffer.

The tick's sweep holds a command for up to twenty steps of 5 cm, and the pose filter carries five measurements a
period. Through the numpy form of :func:`stack.core.rig.hold` each step cost about 100 us (its array handling, not
its arithmetic: 2-5 ms a tick, measured); the same lines (:func:`~stack.core.rig.hold_vector`) built once into a
CasADi graph and called through :class:`~stack.optim.buffered.BufferedFunction` take a few microseconds a call.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from stack.core.kinematics import casadi_math
from stack.core.rig import hold_vector
from stack.core.vehicle import VehicleParams
from stack.optim.buffered import BufferedFunction

HELD_STEPS = 24
"""Steps of one held-path call; a longer path is several calls, each from where the last one ended."""


class HeldPath:
    """``(x0[4], speed, steer, dt) -> [HELD_STEPS + 1, 4]``: the rig from ``x0`` with the wheel inputs held, one RK4
    step of ``dt`` per sample (``x0`` first)."""

    def __init__(self, p: VehicleParams) -> None:
        m = casadi_math()
        x0, v, steer, dt = ca.SX.sym("x0", 4), ca.SX.sym("v"), ca.SX.sym("steer"), ca.SX.sym("dt")
        xs = [x0]
        for _ in range(HELD_STEPS):
            xs.append(hold_vector(xs[-1], v, steer, dt, p, m))
        self._call = BufferedFunction(ca.Function("held_path", [x0, v, steer, dt], [ca.horzcat(*xs)]))

    def __call__(self, x0: np.ndarray, speed: float, steer: float, dt: float) -> np.ndarray:
        (out,) = self._call(x0, speed, steer, dt)
        return out.reshape(HELD_STEPS + 1, 4)  # column-major [4, S + 1] read row-major: one state per row


class Carry:
    """``(x[K, 4], speed, steer, dt) -> x[K, 4]``: up to ``K`` states carried one step with the same wheel inputs."""

    def __init__(self, p: VehicleParams, states: int) -> None:
        m = casadi_math()
        x, v, steer, dt = ca.SX.sym("x", 4), ca.SX.sym("v"), ca.SX.sym("steer"), ca.SX.sym("dt")
        one = ca.Function("carry", [x, v, steer, dt], [hold_vector(x, v, steer, dt, p, m)])
        self._states = states
        self._call = BufferedFunction(one.map(states))
        self._padded = np.zeros((states, 4))

    def __call__(self, x: np.ndarray, speed: float, steer: float, dt: float) -> np.ndarray:
        n = len(x)
        self._padded[:n] = x
        self._padded[n:] = 0.0
        ones = np.ones(self._states)
        (out,) = self._call(self._padded, speed * ones, steer * ones, dt * ones)
        return out.reshape(self._states, 4)[:n]
