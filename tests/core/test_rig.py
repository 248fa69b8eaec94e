"""The one rig model: numpy and CasADi forms agree, the actuator ramps, limits and lags as documented."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from stack.core.config import ModelError
from stack.core.kinematics import casadi_math, rates
from stack.core.rig import actual_vehicle, advance, advance_np, hold, integrate, steer_after
from stack.core.vehicle import VehicleParams

P = VehicleParams()


def _symbolic_advance(steer_lag: float, limits: bool) -> ca.Function:
    x, steer, u = ca.SX.sym("x", 4), ca.SX.sym("steer"), ca.SX.sym("u", 2)
    gain, offset, rate = ca.SX.sym("gain"), ca.SX.sym("offset"), ca.SX.sym("rate", 4)
    xn, sn = advance(tuple(x[i] for i in range(4)), steer, u[0], u[1], 0.1, 3, P, casadi_math(), speed_gain=gain,
                     wheel_offset=offset, rate=tuple(rate[i] for i in range(4)), steer_lag=steer_lag, limits=limits)
    return ca.Function("adv", [x, steer, u, gain, offset, rate], [ca.vertcat(*xn, sn)])


@pytest.mark.parametrize("steer_lag,limits", [(0.0, True), (0.0, False), (0.1, True)])
def test_numpy_and_casadi_forms_agree_to_1e12(steer_lag, limits):
    f = _symbolic_advance(steer_lag, limits)
    rng = np.random.default_rng(7)
    for _ in range(200):
        x = rng.uniform([-20, -20, -4, -4], [20, 20, 4, 4])
        steer = rng.uniform(-0.75, 0.75)
        u = rng.uniform([-2.5, -1.2], [2.5, 1.2])  # beyond the limits, so the clips are exercised
        gain, offset, rate = rng.uniform(0.8, 1.2), rng.uniform(-0.05, 0.05), rng.normal(0, 0.01, 4)
        xn, sn = advance(tuple(x), steer, u[0], u[1], 0.1, 3, P, speed_gain=gain, wheel_offset=offset,
                         rate=tuple(rate), steer_lag=steer_lag, limits=limits)
        np.testing.assert_allclose(np.asarray(f(x, steer, u, gain, offset, rate)).ravel(), [*xn, sn],
                                   rtol=1e-12, atol=1e-12)


def test_the_actuator_ramps_to_the_command_inside_the_rate_limit():
    step = P.max_steer_rate * 0.1
    assert steer_after(0.1, 0.1 + 0.5 * step, 0.1, P) == pytest.approx(0.1 + 0.5 * step)
    assert steer_after(0.1, 0.7, 0.1, P) == pytest.approx(0.1 + step)  # rate-limited
    assert steer_after(0.7, 5.0, 10.0, P) == pytest.approx(P.max_steer)  # angle-limited
    # Within the period the angle moves linearly: many short steps, each holding its mid-ramp angle, converge
    # to what the rig model integrates.
    x = np.array([0.0, 0.0, 0.2, 0.1])
    xn, sn = advance(tuple(x), 0.0, -1.0, 0.5 * step, 0.1, 10, P)
    fine = x.copy()
    n = 2000
    for i in range(n):
        fine = hold(fine, np.array([-1.0, 0.5 * step * (i + 0.5) / n]), 0.1 / n, P)
    assert sn == pytest.approx(0.5 * step)
    np.testing.assert_allclose(xn, fine, atol=1e-9)


def test_a_steer_lag_follows_the_command_exponentially_and_never_faster_than_the_rate_limit():
    lag = 0.1
    _, small = advance((0.0, 0.0, 0.0, 0.0), 0.0, -1.0, 0.02, 0.1, 50, P, steer_lag=lag)
    assert small == pytest.approx(0.02 * (1.0 - math.exp(-1.0)), rel=1e-6)  # one time constant
    _, big = advance((0.0, 0.0, 0.0, 0.0), 0.0, -1.0, 0.7, 0.1, 50, P, steer_lag=lag)
    assert big == pytest.approx(P.max_steer_rate * 0.1, rel=1e-9)  # rate-limited throughout


def test_speed_gain_wheel_offset_and_rate_enter_as_documented():
    x = (1.0, 2.0, 0.3, 0.1)
    xn, _ = advance(x, 0.2, -3.0, 0.2, 0.1, 4, P, speed_gain=1.1, wheel_offset=0.01, rate=(0.0, 0.0, 0.0, 0.05))

    def f(z):
        d = rates(z[2], z[3], -P.max_speed * 1.1, 0.21, P)
        return np.array([d[0], d[1], d[2], d[3] + 0.05])

    np.testing.assert_allclose(xn, integrate(f, np.array(x), 0.1, 4), atol=1e-14)


def test_vectorised_form_broadcasts_over_leading_axes():
    rng = np.random.default_rng(2)
    x = rng.normal(size=(3, 5, 4))
    u = rng.normal(size=(3, 5, 2)) * 0.3
    xn, sn = advance_np(x, np.zeros((3, 5)), u, 0.1, 2, P)
    assert xn.shape == (3, 5, 4) and np.shape(sn) == (3, 5)
    one, _ = advance_np(x[2, 4], 0.0, u[2, 4], 0.1, 2, P)
    np.testing.assert_allclose(xn[2, 4], one, rtol=1e-15)


def test_the_actual_vehicle_adds_the_model_error():
    true = actual_vehicle(P, ModelError(wheelbase=0.01, hitch_offset=-0.05, trailer_wheelbase=0.03))
    assert true.wheelbase == pytest.approx(P.wheelbase + 0.01)
    assert true.hitch_offset == pytest.approx(P.hitch_offset - 0.05)
    assert true.trailer_wheelbase == pytest.approx(P.trailer_wheelbase + 0.03)
    assert true.width == P.width and true.max_steer == P.max_steer
