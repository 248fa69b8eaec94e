"""Offset-free tracking: a Kalman filter on constant model errors, from one-step prediction innovations.

Each tick the model predicts the measured state from the previous measurement and the command that was
applied in between; the innovation (measured minus predicted) is explained by two slowly drifting
parameters, the steering bias ``b`` (delivered steer = command + b) and the speed scale error ``s``
(delivered speed = command * (1 + s)). Estimating ``s`` beside ``b`` matters: a speed error changes the
yaw rate in proportion to the steer, which a bias-only filter would read as a bias that changes sign
along an S-curve. Because consecutive innovations share a measurement, their noise largely telescopes
away in the filtered estimate, so the nominal noise model below is conservative.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from stack.control.ocp import rk4_integrate
from stack.core.angles import wrap_angle
from stack.core.kinematics import symbolic_rhs
from stack.core.vehicle import VehicleParams


@dataclass(frozen=True, slots=True)
class ObserverParams:
    """Noise model and limits of the bias observer (defaults sized for 1 cm / 0.2 deg measurement noise)."""

    position_noise: float = 0.01
    """Measurement noise on positions, std [m]."""
    yaw_noise: float = math.radians(0.2)
    """Measurement noise on yaw angles, std [rad]."""
    process_position: float = 0.003
    """Unmodelled position change per tick, std [m]."""
    process_yaw: float = math.radians(0.1)
    """Unmodelled yaw change per tick (slip, yaw noise), std [rad]."""
    bias_drift: float = math.radians(0.5)
    """Random-walk intensity of the bias [rad / sqrt(s)]: larger tracks faster and noisier."""
    speed_scale_drift: float = 0.01
    """Random-walk intensity of the speed scale error [1 / sqrt(s)]."""
    initial_bias_std: float = math.radians(3.0)
    """Prior std of the bias [rad]."""
    initial_speed_scale_std: float = 0.1
    """Prior std of the speed scale error."""
    max_bias: float = math.radians(10.0)
    """The estimate is clamped to +- this [rad]."""
    max_speed_scale: float = 0.3
    """The speed scale estimate is clamped to +- this."""
    estimate_speed_scale: bool = True
    """Also estimate the speed scale error (otherwise it stays 0)."""


class ModelErrorObserver:
    """Kalman filter on theta = (steer bias, speed scale error), fed by one-step prediction innovations."""

    def __init__(self, vehicle: VehicleParams, params: ObserverParams = ObserverParams(), substeps: int = 2) -> None:
        self.params = params
        x, u = ca.SX.sym("x", 4), ca.SX.sym("u", 2)
        theta, h = ca.SX.sym("theta", 2), ca.SX.sym("h")
        # The step length is symbolic so irregular tick spacing is handled; the integrator is the tracker's.
        u_eff = ca.vertcat((1.0 + theta[1]) * u[0], u[1] + theta[0])
        x_next = rk4_integrate(symbolic_rhs(vehicle).f, x, u_eff, h, substeps)
        self._predict = ca.Function("predict", [x, u, theta, h], [x_next, ca.jacobian(x_next, theta)])
        self.theta = np.zeros(2)
        self.cov = np.diag([params.initial_bias_std**2, params.initial_speed_scale_std**2])
        if not params.estimate_speed_scale:
            self.cov[1, 1] = 0.0

    @property
    def bias(self) -> float:
        """Current steering-bias estimate [rad]."""
        return float(self.theta[0])

    @property
    def speed_gain(self) -> float:
        """Current delivered-per-commanded speed estimate, 1 + s."""
        return float(1.0 + self.theta[1])

    def update(self, y_prev: np.ndarray, u_prev: np.ndarray, y: np.ndarray, h: float) -> None:
        """Fold in one tick: measurement ``y_prev``, command ``u_prev`` held for ``h`` seconds, then ``y``."""
        if h <= 0.0 or not (np.all(np.isfinite(y_prev)) and np.all(np.isfinite(y)) and np.all(np.isfinite(u_prev))):
            return
        pr = self.params
        pred, jac = self._predict(y_prev, u_prev, self.theta, h)
        pred, jac = np.asarray(pred).ravel(), np.asarray(jac)
        e = y - pred
        e[2:] = wrap_angle(e[2:])
        q = np.diag([pr.bias_drift**2 * h, (pr.speed_scale_drift**2 * h) if pr.estimate_speed_scale else 0.0])
        meas = 2.0 * np.array([pr.position_noise, pr.position_noise, pr.yaw_noise, pr.yaw_noise]) ** 2
        proc = np.array([pr.process_position, pr.process_position, pr.process_yaw, pr.process_yaw]) ** 2
        cov = self.cov + q
        s = jac @ cov @ jac.T + np.diag(meas + proc)
        gain = cov @ jac.T @ np.linalg.inv(s)
        self.theta = self.theta + gain @ e
        self.cov = (np.eye(2) - gain @ jac) @ cov
        self.cov = 0.5 * (self.cov + self.cov.T)
        self.theta = np.array([np.clip(self.theta[0], -pr.max_bias, pr.max_bias),
                               np.clip(self.theta[1], -pr.max_speed_scale, pr.max_speed_scale)])
