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

import casadi as ca
import numpy as np

from stack.core.angles import wrap_angle
from stack.core.config import ObserverConfig
from stack.core.kinematics import casadi_math
from stack.core.rig import advance
from stack.core.vehicle import VehicleParams


class ModelErrorObserver:
    """Kalman filter on theta = (steer bias, speed scale error), fed by one-step prediction innovations."""

    def __init__(self, vehicle: VehicleParams, params: ObserverConfig = ObserverConfig(), substeps: int = 2) -> None:
        self.params = params
        x, u = ca.SX.sym("x", 4), ca.SX.sym("u", 2)
        steer, theta, h = ca.SX.sym("steer"), ca.SX.sym("theta", 2), ca.SX.sym("h")
        # The one rig model as the tracker predicts with it; the period is symbolic for irregular ticks.
        x_next, _ = advance(tuple(x[i] for i in range(4)), steer, u[0], u[1], h, substeps, vehicle, casadi_math(),
                            speed_gain=1.0 + theta[1], wheel_offset=theta[0])
        x_next = ca.vertcat(*x_next)
        self._predict = ca.Function("predict", [x, steer, u, theta, h], [x_next, ca.jacobian(x_next, theta)])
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

    def update(self, y_prev: np.ndarray, steer_prev: float, u_prev: np.ndarray, y: np.ndarray, h: float) -> None:
        """Fold in one tick: ``y_prev`` measured with the actuator at ``steer_prev``, ``u_prev`` for ``h`` s, then ``y``."""
        if h <= 0.0 or not (np.all(np.isfinite(y_prev)) and np.all(np.isfinite(y)) and np.all(np.isfinite(u_prev))):
            return
        pr = self.params
        pred, jac = self._predict(y_prev, steer_prev, u_prev, self.theta, h)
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
