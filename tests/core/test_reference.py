"""The time-indexed reference (stack.core.reference): legs and cusps of a plan that changes gear, the rig's leg
from its speed, errors against the leg it drives, and a window that holds at a cusp."""

from __future__ import annotations

import numpy as np
import pytest

from stack.core.kinematics import state_from_trailer
from stack.core.reference import Reference, legs_driven, next_leg, tracking_errors
from stack.core.vehicle import VehicleParams

P = VehicleParams()
DT = 0.1


def test_legs_and_cusps_of_an_out_and_back_plan(out_and_back):
    ref = out_and_back()
    np.testing.assert_array_equal(ref.leg_gears, [1, -1])
    legs = ref.segment_legs
    assert np.all(legs[:30] == 0) and np.all(legs[30:35] == 0) and np.all(legs[35:] == 1)  # the stop ends leg 0
    np.testing.assert_allclose(ref.cusps, [3.0])


def test_a_reference_in_one_gear_has_one_leg_and_no_cusp(out_and_back):
    ref = out_and_back(forward=20, rest=0, back=0)
    np.testing.assert_array_equal(ref.leg_gears, [1])
    assert ref.cusps.shape == (0,) and np.all(ref.segment_legs == 0)


def test_the_rig_moves_to_the_next_leg_only_when_it_drives_that_leg_s_gear_faster_than_the_threshold(out_and_back):
    ref = out_and_back()
    at_cusp, at_start = np.array([2.9, 0.0]), np.array([0.1, 0.0])
    np.testing.assert_allclose(ref.cusp_xy, [[3.0, 0.0]])
    assert next_leg(ref, 0, 1.0, 0.1, at_cusp) == 0  # still forward
    assert next_leg(ref, 0, -0.05, 0.1, at_cusp) == 0  # creeping back: noise at the stop, not the next leg
    assert next_leg(ref, 0, -0.3, 0.1, at_cusp) == 1
    assert next_leg(ref, 0, -0.3, 0.1, at_start) == 0  # backing off at the start, far from the cusp
    assert next_leg(ref, 1, 0.5, 0.1, at_cusp) == 1  # the last leg: nowhere further to go
    speeds = np.array([-0.3, 1.0, 0.5, 0.0, -0.05, -0.2, -1.0, 0.3])
    where = np.array([at_start, [1.0, 0.0], at_cusp, at_cusp, at_cusp, at_cusp, [2.8, 0.0], [2.7, 0.0]])
    np.testing.assert_array_equal(legs_driven(ref, speeds, 0.1, where), [0, 0, 0, 0, 0, 1, 1, 1])


def test_errors_are_taken_against_the_leg_the_rig_drives_not_the_nearest_one(out_and_back):
    ref = out_and_back(back=15)  # the reverse leg goes halfway back: from x = 3 to x = 1.5
    # The trailer at x = 2.5, 0.1 m to the left, heading +x: on both legs' ground.
    x = state_from_trailer(2.5, 0.1, 0.0, 0.0, P)[None]
    on_either, _ = tracking_errors(ref, x, P)
    on_first, _ = tracking_errors(ref, x, P, np.array([0]))
    on_second, _ = tracking_errors(ref, x, P, np.array([1]))
    assert on_either[0] == pytest.approx(0.1) and on_first[0] == pytest.approx(0.1)
    assert on_second[0] == pytest.approx(0.1)
    # At x = 0.5 only the forward leg passes: measured against the reverse leg it is 1 m short of its end.
    x = state_from_trailer(0.5, 0.3, 0.0, 0.0, P)[None]
    assert tracking_errors(ref, x, P, np.array([0]))[0][0] == pytest.approx(0.3)
    assert tracking_errors(ref, x, P, np.array([1]))[0][0] == pytest.approx(np.hypot(1.0, 0.3))


def test_a_window_held_at_a_cusp_stays_there_at_rest(out_and_back):
    ref = out_and_back()
    x, u = ref.window(2.5, 20, DT, until=3.0)
    assert np.all(u[5:, 0] == 0.0) and np.all(u[:5, 0] == 1.0)
    np.testing.assert_allclose(x[5:], np.repeat(ref.state_at(np.array([3.0])), 16, axis=0))
    # Without the hold it runs through the stop into the reverse leg.
    _, u_free = ref.window(2.5, 20, DT)
    assert np.any(u_free[:, 0] < 0.0)


def test_a_speed_within_the_solver_s_tolerance_of_zero_is_rest_not_a_change_of_gear(out_and_back):
    ref = out_and_back()
    u = ref.u.copy()
    u[40, 0] = 5e-9  # on the reverse leg, a stage whose speed sits at its bound of zero, a hair above
    noisy = Reference.from_samples(ref.t, ref.x, u, P)
    np.testing.assert_array_equal(noisy.leg_gears, [1, -1])
    np.testing.assert_allclose(noisy.cusps, ref.cusps)


def test_a_rig_released_short_of_the_cusp_moves_on_once_it_is_nearer_the_next_leg():
    """Forward along +x to (3, 0), then reversing along -y: a rig let go 1.6 m from the cusp drives the new leg."""
    trailer = [(0.1 * k, 0.0, 0.0) for k in range(31)] + [(3.0, -0.1 * k, 0.5 * np.pi) for k in range(1, 31)]
    x = np.array([state_from_trailer(tx, ty, yaw, 0.0, P) for tx, ty, yaw in trailer])
    speed = np.concatenate((np.full(30, 1.0), np.full(30, -1.0), [0.0]))
    ref = Reference.from_samples(DT * np.arange(61), x, np.column_stack((speed, np.zeros(61))), P)
    far = np.array([2.5, -1.5])  # 1.58 m from the cusp, 0.5 m from the new leg, 1.5 m from the old
    assert next_leg(ref, 0, -0.5, 0.1, far) == 1
    assert next_leg(ref, 0, -0.5, 0.1, np.array([0.2, 0.3])) == 0  # backing off near the start: still the first
