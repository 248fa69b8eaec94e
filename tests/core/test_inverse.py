"""Inverse kinematics, paper eqs. (7)-(11) and (15)-(17): Table III numbers and the Fig. 4 study."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.core.inverse import (
    actual_virtual_steer,
    admissible_virtual_steer,
    intermediate_virtual_steer,
    rear_speed_for_trailer_speed,
    steer_for_virtual,
    trailer_speed_for_rear_speed,
    virtual_for_steer,
    virtual_steer_bounds,
)
from stack.core.kinematics import rates, trailer_speed
from stack.core.rig import hold
from stack.core.vehicle import VehicleParams

# Table II rig with Table III's limits, given in radians as the paper states them.
TABLE_II = VehicleParams(wheelbase=2.896, hitch_offset=1.159, trailer_wheelbase=2.693,
                         max_steer=0.75, max_virtual_steer=0.5)
HITCH_TABLE_III = math.radians(10.0)  # the paper's "0.1745 [rad] = 10 [deg]"; 10 deg is what reproduces its digits


def test_table_iii_mapped_bounds():
    lb1, ub1 = virtual_steer_bounds(HITCH_TABLE_III, TABLE_II)
    assert round(math.degrees(lb1), 3) == -10.447
    assert round(math.degrees(ub1), 3) == 30.447


def test_table_iii_admissible_range():
    lo, hi = admissible_virtual_steer(HITCH_TABLE_III, TABLE_II)
    assert round(math.degrees(lo), 3) == -10.447
    assert round(math.degrees(hi), 4) == 28.6479


def test_table_iii_intermediate_virtual_steer():
    assert round(math.degrees(intermediate_virtual_steer(HITCH_TABLE_III, TABLE_II)), 4) == 9.1004


def test_eq15_equals_its_closed_form():
    # Eq. (15)'s numerator and denominator are sin and cos of (hitch - atan(L_H / L tan delta_f)) times the same
    # positive factor, so delta_T = hitch - atan(L_H / L tan delta_f) wherever that lies within +-90 deg.
    rng = np.random.default_rng(7)
    hitch = rng.uniform(-1.0, 1.0, 500)
    delta_f = rng.uniform(-0.75, 0.75, 500)
    closed = hitch - np.arctan(TABLE_II.hitch_offset / TABLE_II.wheelbase * np.tan(delta_f))
    np.testing.assert_allclose(virtual_for_steer(hitch, delta_f, TABLE_II), closed, atol=1e-12)


def test_admissible_range_is_empty_at_extreme_hitch():
    # At 80 deg hitch the realisable range is [59.55, 100.45] deg, which misses [-28.65, 28.65] deg entirely:
    # eq. (16) must come out empty (lo > hi), the jackknife region where the planner has no primitive.
    lo, hi = admissible_virtual_steer(math.radians(80.0), TABLE_II)
    assert lo > hi


def test_admissible_virtual_steers_are_realisable_at_any_hitch():
    # The point of eq. (16): every admissible delta_T maps through eq. (10) to a steer within the rig's limit.
    # Sweeps the whole physical hitch range, including beyond 69.55 deg where L cos(h) + L_H sin(h) tan(delta_f)
    # changes sign at the steering limit.
    for hitch in np.radians(np.arange(-89.0, 89.5, 0.5)):
        lo, hi = admissible_virtual_steer(hitch, TABLE_II)
        if lo > hi:
            continue
        for delta_t in (lo, 0.5 * (lo + hi), hi):
            steer = steer_for_virtual(hitch, delta_t, TABLE_II)
            assert abs(steer) <= TABLE_II.max_steer + 1e-9, (
                f"hitch {math.degrees(hitch):.1f} deg: admissible delta_T {math.degrees(delta_t):.2f} deg "
                f"needs delta_f {math.degrees(steer):.2f} deg")


def _random_hitch_and_virtual(rng, n=200):
    hitch = rng.uniform(-math.radians(60), math.radians(60), n)
    lo, hi = admissible_virtual_steer(hitch, TABLE_II)
    ok = lo <= hi
    return hitch[ok], rng.uniform(lo[ok], hi[ok])


def test_eq10_then_eq15_round_trips():
    hitch, delta_t = _random_hitch_and_virtual(np.random.default_rng(4))
    assert len(hitch) > 100
    delta_f = steer_for_virtual(hitch, delta_t, TABLE_II)
    assert np.all(np.abs(delta_f) <= TABLE_II.max_steer + 1e-12)  # admissible virtual steers are realisable
    np.testing.assert_allclose(virtual_for_steer(hitch, delta_f, TABLE_II), delta_t, atol=1e-12)


def test_eq15_then_eq10_round_trips():
    rng = np.random.default_rng(5)
    hitch = rng.uniform(-math.radians(60), math.radians(60), 200)
    delta_f = rng.uniform(-0.75, 0.75, 200)
    delta_t = virtual_for_steer(hitch, delta_f, TABLE_II)
    np.testing.assert_allclose(steer_for_virtual(hitch, delta_t, TABLE_II), delta_f, atol=1e-12)


def test_eqs_7_to_9_hold_in_the_forward_model():
    # Steering with eq. (10) at rear speed eq. (9) makes the forward model (eqs. 3, 4-6) show exactly the trailer
    # speed V_T, the trailer yaw rate of eq. (7) and the car yaw rate of eq. (8).
    hitch, delta_t = _random_hitch_and_virtual(np.random.default_rng(6))
    v_t = -1.0
    v_r = rear_speed_for_trailer_speed(v_t, hitch, delta_t)
    np.testing.assert_allclose(trailer_speed_for_rear_speed(v_r, hitch, delta_t), v_t, rtol=1e-12)
    delta_f = steer_for_virtual(hitch, delta_t, TABLE_II)
    psi2 = np.zeros_like(hitch)
    _, _, dpsi1, dpsi2 = rates(hitch, psi2, v_r, delta_f, TABLE_II)
    np.testing.assert_allclose(trailer_speed(hitch, psi2, v_r, delta_f, TABLE_II), v_t, rtol=1e-12)
    np.testing.assert_allclose(dpsi2, v_t / TABLE_II.trailer_wheelbase * np.tan(delta_t), atol=1e-12)
    eq8 = v_t / TABLE_II.hitch_offset * (np.sin(hitch) - np.cos(hitch) * np.tan(delta_t))
    np.testing.assert_allclose(dpsi1, eq8, atol=1e-12)


def test_fig4_actual_virtual_steer_follows_the_desired_profile():
    """The paper's Fig. 3/4 study: desired delta_T -> eq. (10) -> model -> eq. (11) actual delta_T.

    Table II rig, V_R = -1 m/s, desired delta_T = 0.3 sin(0.4 t) rad for 20 s, steer updated every 0.01 s and
    held in between. At the update instants eq. (11) returns the desired value to rounding (measured 1.7e-14 deg);
    the worst point is the end of each hold, where the hitch has moved under the held steer. Measured there:
    0.069 deg against the desired value at that time, 0.089 deg against the value the steer was computed for.
    """
    dt, n = 0.01, 2000
    desired = lambda t: 0.3 * math.sin(0.4 * t)  # noqa: E731
    x = np.zeros(4)
    at_update, end_of_hold, steers = [], [], []
    for k in range(n):
        t = k * dt
        u = np.array([-1.0, steer_for_virtual(x[2] - x[3], desired(t), TABLE_II)])
        at_update.append(actual_virtual_steer(x, u, TABLE_II) - desired(t))
        x = hold(x, u, dt, TABLE_II)
        end_of_hold.append(max(abs(actual_virtual_steer(x, u, TABLE_II) - desired(t + dt)),
                               abs(actual_virtual_steer(x, u, TABLE_II) - desired(t))))
        steers.append(u[1])
    assert math.degrees(np.max(np.abs(at_update))) < 1e-9
    assert math.degrees(np.max(end_of_hold)) < 0.1
    # The study stays within the rig's steering limit and really moves the hitch (not a trivial profile).
    assert np.max(np.abs(steers)) <= TABLE_II.max_steer
    assert np.max(np.abs(steers)) > 0.3


@pytest.mark.parametrize("psi2", [0.0, 1.2, -2.5, 3.0])
def test_eq11_is_independent_of_the_trailer_heading(psi2):
    # Eq. (11) subtracts psi2 from a direction in the world frame; the result must not depend on psi2 itself.
    hitch, delta_t = 0.2, 0.15
    u = np.array([-1.0, steer_for_virtual(hitch, delta_t, TABLE_II)])
    x = np.array([0.0, 0.0, psi2 + hitch, psi2])
    assert actual_virtual_steer(x, u, TABLE_II) == pytest.approx(delta_t, abs=1e-12)
