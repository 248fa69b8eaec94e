"""The simulated rig: the one rig model (:mod:`stack.core.rig`) at a fine step, plus collision events.

The steering actuator is a state: it ramps towards the command at no more than ``max_steer_rate`` and
stops at ``max_steer`` (or lags behind it, with a model error); the wheels then see the actuator angle plus
the steering bias and noise. Speed is delivered with a scale error and clipped to ``max_speed``. Its
vehicle parameters are the true rig's, which may differ from the planner's and the tracker's.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from stack.optim.blocks import plant_function
from stack.core.vehicle import VehicleParams
from stack.core.world import FootprintChecker, bounds_clearance
from stack.core.footprint import body_polygons, fold_angle
from stack.core.moving import MovingObstacle, moving_clearances, touched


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

    steer_lag: float = 0.0
    """First-order time constant of the steering actuator [s] (a model error; 0: it ramps as commanded)."""
    moving: tuple[MovingObstacle, ...] = ()
    """Obstacles moving through the world: touching one is a collision too."""
    _advance: ca.Function = field(init=False, repr=False, compare=False)
    """One period of the one rig model (:func:`stack.optim.blocks.plant_function`)."""
    _fold: float = field(init=False, repr=False, compare=False)
    """The |hitch| at which the bodies touch (:func:`stack.core.footprint.fold_angle`): self-overlap depends on the
    hitch alone, so one number found here replaces a polygon test per tick."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "_advance", plant_function(self.params, self.period, self.substeps, self.steer_lag))
        object.__setattr__(self, "_fold", fold_angle(self.params))

    def delivered(self, state: PlantState, u_cmd: np.ndarray, tick: TickInput) -> tuple[float, float]:
        """(speed, wheel angle) the rig sees at the start of a period under command ``u_cmd``."""
        p = self.params
        speed = float(np.clip(u_cmd[0], -p.max_speed, p.max_speed)) * tick.speed_scale
        return speed, state.steer + tick.steer_offset

    def step(self, state: PlantState, u_cmd: np.ndarray, tick: TickInput) -> PlantState:
        """Advance one control period under command ``u_cmd = (v_r, delta_f)`` with the one rig model."""
        z = np.asarray(self._advance(np.append(state.x, state.steer), u_cmd, tick.speed_scale, tick.steer_offset,
                                     tick.rate)).ravel()
        return PlantState(z[:4], float(z[4]))

    def moving_clearance(self, state: PlantState, t: float) -> np.ndarray:
        """``[M]`` exact distance from the rig to each moving obstacle at time ``t`` [m] (negative: overlap)."""
        return moving_clearances(state.x, self.params, self.moving, t) if self.moving else np.zeros(0)

    def hit(self, state: PlantState, moving: np.ndarray) -> str:
        """What a colliding rig touches (:func:`stack.core.moving.touched`; ``moving`` from :meth:`moving_clearance`)."""
        return touched(state.x, self.params, self.checker.world.obstacles, self.moving, moving)

    def event(self, state: PlantState, clearance: float | None = None,
              moving: np.ndarray | None = None) -> str | None:
        """'jackknife' (hitch past its limit or the bodies folded onto each other), 'left_map' or 'collision'.

        ``clearance`` is the state's exact clearance (:meth:`FootprintChecker.clearance`) when the caller has it;
        ``moving`` its distances to the moving obstacles now (:meth:`moving_clearance`), where there are any.
        """
        x = state.x
        hitch = abs(x[2] - x[3])
        if hitch > self.params.max_hitch or hitch >= self._fold:
            return "jackknife"
        if float(bounds_clearance(body_polygons(x, self.params), self.checker.world.bounds).min()) < 0.0:
            return "left_map"
        if (float(self.checker.clearance(x)) if clearance is None else clearance) < 0.0:
            return "collision"
        if moving is not None and moving.size and float(moving.min()) < 0.0:
            return "collision"
        return None
