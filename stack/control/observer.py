"""Offset-free tracking and the rig's own geometry: a Kalman filter on constant model errors, from one-step
prediction innovations.

Each tick the model predicts the measured state from the previous measurement and the command that was
applied in between; the innovation (measured minus predicted) is explained by slowly drifting parameters:

- the steering bias ``b`` (delivered steer = command + b) and the speed scale error ``s`` (delivered speed =
  command * (1 + s)). Estimating ``s`` beside ``b`` matters: a speed error changes the yaw rate in proportion
  to the steer, which a bias-only filter would read as a bias that changes sign along an S-curve;
- with ``estimate_geometry``, the errors of the believed hitch offset ``dL_H`` and trailer wheelbase ``dL_T``,
  and the hitch-angle sensor's bias ``h`` (measured hitch = true hitch + h). The trailer's yaw rate is
  ``v / L_T (sin(phi) - L_H / L cos(phi) tan(delta))``: straight driving shows ``h`` (a measured hitch angle
  that does not close), a steady turn the combination that sets where the trailer axle sits, and the
  transients into and out of turns separate the two lengths.

Because consecutive innovations share a measurement, their noise largely telescopes away in the filtered
estimate, so the nominal noise model below is conservative.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from stack.core.angles import wrap_angle
from stack.core.config import ObserverConfig
from stack.core.kinematics import casadi_math
from stack.core.records import GeometryEstimate
from stack.core.rig import advance
from stack.optim.buffered import BufferedFunction
from stack.core.vehicle import VehicleParams

BIAS, SPEED, HITCH_OFFSET, TRAILER_WHEELBASE, HITCH_BIAS = range(5)
"""Positions in the parameter vector ``theta``."""
N_THETA = 5
N_RIG = 5
"""The filter's rig state: (x_r, y_r, psi1, psi2) and the steering actuator's angle; the parameters follow it."""


class ModelErrorObserver:
    """Extended Kalman filter on the rig state and theta = (steer bias, speed scale error, dL_H, dL_T, hitch-sensor
    bias); the last three stay at 0 without ``params.estimate_geometry``.

    The rig state is filtered with the parameters rather than differenced out of consecutive measurements: a
    geometry error shows as a yaw drift of a few hundredths of a degree per tick, under 0.2 deg of noise, and only
    a filter that carries the state lets that drift add up over the manoeuvre (one-step innovations gained about
    nothing on the lengths over a parallel park, measured).
    """

    def __init__(self, vehicle: VehicleParams, params: ObserverConfig = ObserverConfig(), substeps: int = 2) -> None:
        """``vehicle``: the believed rig, the one the estimates are errors of; they start where ``params`` says (its
        ``initial_*``: the vehicle's lengths within a tape measure's 5 cm, or a calibration's result)."""
        self.params = params
        self._vehicle = vehicle
        self._on = np.array([True, params.estimate_speed_scale] + [params.estimate_geometry] * 3)
        self._theta_cov0 = np.diag(np.where(self._on, [params.initial_bias_std ** 2,
                                                       params.initial_speed_scale_std ** 2,
                                                       params.initial_hitch_offset_std ** 2,
                                                       params.initial_trailer_wheelbase_std ** 2,
                                                       params.initial_hitch_bias_std ** 2], 0.0))
        self._r = np.array([params.position_noise, params.position_noise, params.yaw_noise, params.hitch_noise]) ** 2
        # One filter step (prediction, gain, update, the Joseph covariance) as one CasADi function through its
        # buffer: the same lines in numpy cost 0.27 ms a tick (measured), most of it numpy's per-call overhead.
        self._step = BufferedFunction(_filter_step(vehicle, params, substeps, self._on, self._r))
        self._fix_step = BufferedFunction(_fix_step(vehicle, params, self._on))
        self.z = np.zeros(N_RIG + N_THETA)
        if params.estimate_geometry:
            self.z[N_RIG + HITCH_OFFSET] = params.initial_hitch_offset_error
            self.z[N_RIG + TRAILER_WHEELBASE] = params.initial_trailer_wheelbase_error
            self.z[N_RIG + HITCH_BIAS] = params.initial_hitch_bias
        self.cov = np.zeros((N_RIG + N_THETA, N_RIG + N_THETA))
        self.cov[N_RIG:, N_RIG:] = self._theta_cov0
        if params.estimate_geometry:
            i, j = N_RIG + HITCH_OFFSET, N_RIG + TRAILER_WHEELBASE
            self.cov[i, j] = self.cov[j, i] = params.initial_length_correlation * \
                params.initial_hitch_offset_std * params.initial_trailer_wheelbase_std
        self._last: np.ndarray | None = None

    @property
    def theta(self) -> np.ndarray:
        """The parameter estimates, in the order of :data:`BIAS` ... :data:`HITCH_BIAS`."""
        return self.z[N_RIG:]

    @property
    def bias(self) -> float:
        """Current steering-bias estimate [rad]."""
        return float(self.theta[BIAS])

    @property
    def speed_gain(self) -> float:
        """Current delivered-per-commanded speed estimate, 1 + s."""
        return float(1.0 + self.theta[SPEED])

    @property
    def hitch_bias(self) -> float:
        """Current hitch-sensor bias estimate [rad] (measured minus true)."""
        return float(self.theta[HITCH_BIAS])

    def geometry(self) -> GeometryEstimate:
        """The lengths and the hitch sensor as estimated now, with their standard deviations."""
        c, v, i, j = self.cov, self._vehicle, N_RIG + HITCH_OFFSET, N_RIG + TRAILER_WHEELBASE
        sd = np.sqrt(np.maximum(np.diag(c), 0.0))
        axle = float(np.sqrt(max(c[i, i] + c[j, j] + 2.0 * c[i, j], 0.0)))
        return GeometryEstimate(v.hitch_offset + float(self.theta[HITCH_OFFSET]),
                                v.trailer_wheelbase + float(self.theta[TRAILER_WHEELBASE]), self.hitch_bias,
                                float(sd[i]), float(sd[j]), float(sd[N_RIG + HITCH_BIAS]), axle)

    def corrected(self, y: np.ndarray) -> np.ndarray:
        """A measurement with the estimated hitch-sensor bias taken out: the trailer yaw as the rig has it."""
        out = np.array(y, dtype=float)
        out[3] += self.theta[HITCH_BIAS]
        return out

    def _restart(self, y: np.ndarray, steer: float) -> None:
        """The rig state from the measurement ``y`` and the actuator at ``steer`` (the last command) alone; the
        parameters and their covariance carry over."""
        self.z[:4] = self.corrected(y)
        self.z[4] = steer
        self.cov[:N_RIG, :] = 0.0
        self.cov[:, :N_RIG] = 0.0
        self.cov[:4, :4] = np.diag(self._r[:3].tolist() + [self._r[2] + self._r[3]])
        self.cov[4, 4] = self.params.steer_noise ** 2

    def trailer_fix(self, fix: np.ndarray) -> None:
        """Fold in a trailer GNSS fix ``(x_t, y_t, psi2)`` taken with the measurement the last :meth:`update` ended on
        (nothing before the first update: the filter has no rig state yet)."""
        if self._last is None or not np.all(np.isfinite(fix)):
            return
        fix = np.array(fix, dtype=float)
        fix[2] = self.z[3] + wrap_angle(fix[2] - self.z[3])
        z, cov = self._fix_step(self.z, self.cov, fix)
        self.z = z.ravel()
        cov = cov.reshape(N_RIG + N_THETA, N_RIG + N_THETA)
        self.cov = 0.5 * (cov + cov.T)

    def update(self, y_prev: np.ndarray, steer_prev: float, u_prev: np.ndarray, y: np.ndarray, h: float) -> None:
        """Fold in one tick: ``y_prev`` measured with the actuator commanded to ``steer_prev`` the tick before,
        ``u_prev`` for ``h`` s, then ``y`` (raw measurements, the hitch sensor's bias still in them). The filter
        carries the actuator's angle itself (``params.steer_lag``); when ``y_prev`` is not the measurement the last
        update ended on (a gap: ticks this filter did not see), the rig state starts again from ``y_prev`` and the
        actuator from ``steer_prev``."""
        if h <= 0.0 or not (np.all(np.isfinite(y_prev)) and np.all(np.isfinite(y)) and np.all(np.isfinite(u_prev))):
            return
        if self._last is None or not np.array_equal(self._last[:2], np.asarray(y_prev)[:2]):
            self._restart(y_prev, steer_prev)
        self.z[2:4] = np.asarray(y_prev)[2:4] + wrap_angle(self.z[2:4] - np.asarray(y_prev)[2:4])
        z, cov = self._step(self.z, self.cov, u_prev, h, y)
        self.z = z.ravel()
        cov = cov.reshape(N_RIG + N_THETA, N_RIG + N_THETA)
        self.cov = 0.5 * (cov + cov.T)
        self._last = np.array(y, dtype=float)


def _filter_step(vehicle: VehicleParams, params: ObserverConfig, substeps: int, on: np.ndarray,
                 r: np.ndarray) -> ca.Function:
    """``(z[10], P[10, 10], u[2], h, y[4]) -> (z+, P+)``: one extended-Kalman step of :class:`ModelErrorObserver`.

    The prediction is the one rig model over ``h`` from the filter's actuator angle under the command ``u``, the
    actuator following it through ``params.steer_lag`` as a power-steering actuator does (a lag the model left out
    read as a hitch-sensor bias of the wrong sign, measured: -0.3 deg for a true 0 at a 0.2 s lag), the parameters
    constant but for their random walks. The measurement is (x, y, psi1, the measured hitch angle, which reads
    psi1 - psi2 plus the sensor's bias) with noise ``r``; the parameters ``on`` marks estimated (the others keep
    their value and no covariance); the estimates stay within their limits.
    """
    n = N_RIG + N_THETA
    z, cov, u = ca.SX.sym("z", n), ca.SX.sym("P", n, n), ca.SX.sym("u", 2)
    h, y = ca.SX.sym("h"), ca.SX.sym("y", 4)
    theta = z[N_RIG:]
    rig = dataclasses.replace(vehicle, hitch_offset=vehicle.hitch_offset + theta[HITCH_OFFSET],
                              trailer_wheelbase=vehicle.trailer_wheelbase + theta[TRAILER_WHEELBASE])
    # The one rig model as the plant applies a command; the period is symbolic for irregular ticks.
    x_next, steer_next = advance(tuple(z[i] for i in range(4)), z[4], u[0], u[1], h, substeps, rig, casadi_math(),
                                 speed_gain=1.0 + theta[SPEED], wheel_offset=theta[BIAS], steer_lag=params.steer_lag)
    z_pred = ca.vertcat(*x_next, steer_next, theta)
    jac = ca.jacobian(z_pred, z)
    pr = params
    drift = np.where(on, [pr.bias_drift, pr.speed_scale_drift, pr.length_drift, pr.length_drift,
                          pr.hitch_bias_drift], 0.0) ** 2
    q = ca.diag(ca.vertcat(*([pr.process_position ** 2] * 2 + [pr.process_yaw ** 2] * 2 + [pr.steer_noise ** 2]),
                           ca.DM(drift) * h))
    p_pred = jac @ cov @ jac.T + q
    meas = np.zeros((4, n))
    meas[0, 0] = meas[1, 1] = meas[2, 2] = meas[3, 2] = 1.0
    meas[3, 3] = -1.0
    meas[3, N_RIG + HITCH_BIAS] = 1.0
    hm, rm = ca.DM(meas), ca.DM(np.diag(r))
    e = ca.vertcat(y[0], y[1], y[2], y[2] - y[3]) - hm @ z_pred
    e = ca.vertcat(e[0], e[1], ca.atan2(ca.sin(e[2]), ca.cos(e[2])), ca.atan2(ca.sin(e[3]), ca.cos(e[3])))
    s = hm @ p_pred @ hm.T + rm
    gain = ca.DM(np.diag(np.concatenate(([1.0] * N_RIG, on.astype(float))))) @ ca.solve(s, hm @ p_pred).T
    z_new = z_pred + gain @ e
    limits = np.array([pr.max_bias, pr.max_speed_scale, pr.max_length_error, pr.max_length_error, pr.max_hitch_bias])
    z_new = ca.vertcat(z_new[:N_RIG], ca.fmin(ca.fmax(z_new[N_RIG:], -limits), limits))
    i_kh = ca.DM.eye(n) - gain @ hm
    p_new = i_kh @ p_pred @ i_kh.T + gain @ rm @ gain.T  # Joseph form: stays positive definite
    return ca.Function("observer_step", [z, cov, u, h, y], [z_new, p_new])


def _fix_step(vehicle: VehicleParams, params: ObserverConfig, on: np.ndarray) -> ca.Function:
    """``(z[10], P[10, 10], fix[3]) -> (z+, P+)``: the update of :class:`ModelErrorObserver` by a trailer GNSS fix, the
    trailer axle's position (where the estimated lengths put it from the car's pose) and the trailer's yaw."""
    n = N_RIG + N_THETA
    z, cov, fix = ca.SX.sym("z", n), ca.SX.sym("P", n, n), ca.SX.sym("fix", 3)
    lh = vehicle.hitch_offset + z[N_RIG + HITCH_OFFSET]
    lt = vehicle.trailer_wheelbase + z[N_RIG + TRAILER_WHEELBASE]
    predicted = ca.vertcat(z[0] - lh * ca.cos(z[2]) - lt * ca.cos(z[3]), z[1] - lh * ca.sin(z[2]) - lt * ca.sin(z[3]),
                           z[3])
    hm = ca.jacobian(predicted, z)
    rm = ca.DM(np.diag(np.array([params.trailer_position_noise] * 2 + [params.trailer_yaw_noise]) ** 2))
    s = hm @ cov @ hm.T + rm
    gain = ca.DM(np.diag(np.concatenate(([1.0] * N_RIG, on.astype(float))))) @ ca.solve(s, hm @ cov).T
    z_new = z + gain @ (fix - predicted)
    i_kh = ca.DM.eye(n) - gain @ hm
    return ca.Function("observer_fix", [z, cov, fix], [z_new, i_kh @ cov @ i_kh.T + gain @ rm @ gain.T])
