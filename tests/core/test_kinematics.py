"""The kinematic model, paper eqs. (1)-(6): consistency with the hitch geometry and closed-form cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.core.kinematics import rates, state_from_trailer, trailer_axle, trailer_speed
from stack.core.rig import hold, hold_rollout
from stack.core.vehicle import VehicleParams

P = VehicleParams()  # the paper's Table II / Table V rig


def _augmented_rhs(z: np.ndarray, u: np.ndarray, p: VehicleParams) -> np.ndarray:
    """Eqs. (1)-(6) with the trailer axle position (x_T, y_T) integrated by eqs. (4)-(5) alongside the state."""
    psi1, psi2, v_r, delta_f = z[2], z[3], u[0], u[1]
    v_t = trailer_speed(psi1, psi2, v_r, delta_f, p)
    return np.array([*rates(psi1, psi2, v_r, delta_f, p), v_t * math.cos(psi2), v_t * math.sin(psi2)])


def _rk4_augmented(z: np.ndarray, u: np.ndarray, dt: float, p: VehicleParams) -> np.ndarray:
    k1 = _augmented_rhs(z, u, p)
    k2 = _augmented_rhs(z + 0.5 * dt * k1, u, p)
    k3 = _augmented_rhs(z + 0.5 * dt * k2, u, p)
    k4 = _augmented_rhs(z + dt * k3, u, p)
    return z + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _steady_hitch(delta_f: float, p: VehicleParams) -> float:
    """Hitch angle at which psi2_dot = psi1_dot under constant steer.

    Eq. (6) = eq. (3): sin(h) - L_H k cos(h) = L_T k with k = tan(delta_f) / L, i.e.
    sqrt(1 + (L_H k)^2) sin(h - atan(L_H k)) = L_T k, so h = atan(L_H k) + asin(L_T k / sqrt(1 + (L_H k)^2)).
    (Geometrically: atan(L_H / R) + atan(L_T / R_T) with R = 1/k the rear-axle turn radius.)
    """
    k = math.tan(delta_f) / p.wheelbase
    return math.atan(p.hitch_offset * k) + math.asin(p.trailer_wheelbase * k / math.hypot(1.0, p.hitch_offset * k))


def test_integrated_trailer_position_matches_the_hitch_geometry():
    # 30 s of reversing and driving forward with the steer swinging both ways, so every term of eqs. (4)-(6)
    # matters. Open-loop reversing folds the hitch far past any jackknife limit; the identity must hold there too.
    # Measured worst gap between the integrated and the geometric trailer axle: 4.3e-13 m.
    dt, n = 0.002, 15_000
    x0 = state_from_trailer(1.0, -2.0, 0.3, 0.4, P)
    z = np.concatenate((x0, trailer_axle(x0, P)))
    x_lib = x0.copy()
    worst_geom = worst_lib = max_hitch = 0.0
    for k in range(n):
        t = k * dt
        u = np.array([-1.0 + 1.6 * math.sin(0.2 * t), 0.6 * math.sin(0.35 * t + 0.5)])
        z = _rk4_augmented(z, u, dt, P)
        x_lib = hold(x_lib, u, dt, P)
        worst_geom = max(worst_geom, float(np.abs(z[4:] - trailer_axle(z[:4], P)).max()))
        worst_lib = max(worst_lib, float(np.abs(z[:4] - x_lib).max()))
        max_hitch = max(max_hitch, abs(z[2] - z[3]))
    assert worst_geom < 1e-9, "eqs. (4)-(5) drift away from the trailer axle given by the hitch geometry"
    assert worst_lib < 1e-12, "the library RK4 disagrees with a plain RK4 of the same equations"
    assert max_hitch > 0.5  # the hitch really moved, so the check above is not the trivial straight-line case


@pytest.mark.parametrize("v_r", [-1.0, 2.0])
@pytest.mark.parametrize("yaw", [0.0, 2.1])
def test_straight_line_with_zero_steer_and_zero_hitch(v_r, yaw):
    x0 = state_from_trailer(3.0, 4.0, yaw, 0.0, P)
    dt, steps = 0.1, 50
    traj = hold_rollout(x0, np.array([v_r, 0.0]), dt, steps, P)
    t = np.arange(steps + 1) * dt
    np.testing.assert_allclose(traj[:, 0], x0[0] + v_r * t * math.cos(yaw), atol=1e-12)
    np.testing.assert_allclose(traj[:, 1], x0[1] + v_r * t * math.sin(yaw), atol=1e-12)
    np.testing.assert_allclose(traj[:, 2], yaw, atol=1e-15)
    np.testing.assert_allclose(traj[:, 3], yaw, atol=1e-15)  # the hitch stays 0
    # The trailer follows on the same line, L_H + L_T behind the rear axle.
    tr = trailer_axle(traj, P)
    back = P.hitch_offset + P.trailer_wheelbase
    np.testing.assert_allclose(tr[:, 0], traj[:, 0] - back * math.cos(yaw), atol=1e-12)
    np.testing.assert_allclose(tr[:, 1], traj[:, 1] - back * math.sin(yaw), atol=1e-12)


@pytest.mark.parametrize("delta_f", [0.3, -0.5])
def test_steady_turn_forward(delta_f):
    v_r, dt, steps = 1.0, 0.01, 8000  # 80 s, about 30 hitch time constants (L_T / v_r)
    x0 = state_from_trailer(0.0, 0.0, 0.2, 0.0, P)
    traj = hold_rollout(x0, np.array([v_r, delta_f]), dt, steps, P)
    t = np.arange(steps + 1) * dt

    # Eq. (3): car yaw rate v / L tan(delta).
    np.testing.assert_allclose(traj[:, 2], x0[2] + v_r / P.wheelbase * math.tan(delta_f) * t, atol=1e-10)

    # Eqs. (1)-(2): the rear axle on a circle of radius L / tan(delta) about a fixed centre.
    radius = P.wheelbase / math.tan(delta_f)
    centre = x0[:2] + radius * np.array([-math.sin(x0[2]), math.cos(x0[2])])
    np.testing.assert_allclose(np.hypot(*(traj[:, :2] - centre).T), abs(radius), atol=1e-8)

    # Forward motion is stable: the hitch angle settles where psi2_dot = psi1_dot.
    hitch = traj[:, 2] - traj[:, 3]
    steady = _steady_hitch(delta_f, P)
    assert abs(hitch[-1] - steady) < 1e-8
    assert abs(hitch[0] - steady) > 0.1  # it did have to converge
    # ... and then the trailer axle runs on its own circle about the same centre, radius sqrt(R_H^2 - L_T^2).
    r_trailer = math.sqrt(radius**2 + P.hitch_offset**2 - P.trailer_wheelbase**2)
    tail = trailer_axle(traj[-500:], P)
    np.testing.assert_allclose(np.hypot(*(tail - centre).T), r_trailer, atol=1e-6)


def test_reverse_steady_turn_is_unstable():
    # Why the paper needs inverse kinematics at all: reversing, the same equilibrium repels the hitch angle.
    delta_f = 0.3
    steady = _steady_hitch(delta_f, P)
    x0 = np.array([0.0, 0.0, steady + 1e-3, 0.0])
    traj = hold_rollout(x0, np.array([-1.0, delta_f]), 0.01, 1000, P)
    hitch = traj[:, 2] - traj[:, 3]
    # The linearised growth rate is |v| / L_T (cos h + L_H k sin h), about 0.36 /s: some 36x in 10 s.
    assert abs(hitch[-1] - steady) > 10 * 1e-3
    assert np.all(np.diff(np.abs(hitch - steady)) > 0)


def test_state_from_trailer_places_the_trailer_axle():
    rng = np.random.default_rng(1)
    for _ in range(20):
        xt, yt, yaw, hitch = rng.uniform(-10, 10), rng.uniform(-10, 10), rng.uniform(-4, 4), rng.uniform(-1, 1)
        x = state_from_trailer(xt, yt, yaw, hitch, P)
        np.testing.assert_allclose(trailer_axle(x, P), [xt, yt], atol=1e-12)
        assert x[3] == pytest.approx(yaw) and x[2] - x[3] == pytest.approx(hitch)
