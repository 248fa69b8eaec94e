"""The simulated rig: the one kinematic model, RK4 at a fine step, actuators as a real car has them.

The steering actuator is a state: it slews towards the command at no more than ``max_steer_rate`` and
stops at ``max_steer``; the wheels then see the actuator angle plus the steering bias and noise. Speed
is delivered with a scale error and clipped to ``max_speed``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stack.core.kinematics import derivative
from stack.core.vehicle import VehicleParams
from stack.core.world import FootprintChecker, bounds_clearance
from stack.core.footprint import body_polygons, self_overlap


@dataclass(frozen=True, slots=True)
class PlantState:
    """True state of the rig and its steering actuator."""

    x: np.ndarray
    """``[4]`` (x_r, y_r, psi1, psi2)."""
    steer: float
    """Actuator steer angle [rad] (before bias and noise)."""


@dataclass(frozen=True, slots=True)
class TickInput:
    """What acts on the plant during one control period besides the command."""

    steer_offset: float
    """Bias plus noise on the delivered wheel angle [rad]."""
    speed_scale: float
    """Delivered speed factor."""
    rate: np.ndarray
    """``[4]`` additive state-rate disturbance held over the tick."""


@dataclass(frozen=True, slots=True)
class Plant:
    """Integrates one control period at a time; pure: the state goes in and comes out."""

    params: VehicleParams
    """The rig."""
    period: float
    """Control period [s]."""
    substeps: int
    """RK4 steps per period."""
    checker: FootprintChecker
    """For collision and map-edge events."""

    def delivered(self, state: PlantState, u_cmd: np.ndarray, tick: TickInput) -> tuple[float, float, float]:
        """(speed, actuator angle after one period, wheel angle at the start) the rig sees."""
        p = self.params
        speed = float(np.clip(u_cmd[0], -p.max_speed, p.max_speed)) * tick.speed_scale
        target = float(np.clip(u_cmd[1], -p.max_steer, p.max_steer))
        step = p.max_steer_rate * self.period
        steer_end = state.steer + float(np.clip(target - state.steer, -step, step))
        return speed, steer_end, state.steer + tick.steer_offset

    def step(self, state: PlantState, u_cmd: np.ndarray, tick: TickInput) -> PlantState:
        """Advance one control period under command ``u_cmd = (v_r, delta_f)``."""
        speed, steer_end, _ = self.delivered(state, u_cmd, tick)
        h = self.period / self.substeps
        x = np.asarray(state.x, dtype=float)
        for i in range(self.substeps):
            # The actuator slews linearly over the period; each sub-step holds its mid-point angle.
            a = state.steer + (steer_end - state.steer) * (i + 0.5) / self.substeps
            u = np.array([speed, a + tick.steer_offset])
            k1 = derivative(x, u, self.params) + tick.rate
            k2 = derivative(x + 0.5 * h * k1, u, self.params) + tick.rate
            k3 = derivative(x + 0.5 * h * k2, u, self.params) + tick.rate
            k4 = derivative(x + h * k3, u, self.params) + tick.rate
            x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        return PlantState(x, steer_end)

    def event(self, state: PlantState) -> str | None:
        """'jackknife' (hitch past its limit or the bodies folded onto each other), 'left_map' or 'collision'."""
        x = state.x
        if abs(x[2] - x[3]) > self.params.max_hitch or bool(self_overlap(x, self.params)):
            return "jackknife"
        if float(bounds_clearance(body_polygons(x, self.params), self.checker.world.bounds).min()) < 0.0:
            return "left_map"
        if float(self.checker.clearance(x)) < 0.0:
            return "collision"
        return None
