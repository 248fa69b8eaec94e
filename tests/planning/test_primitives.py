"""Motion primitives (stack.planning.primitives): virtual-steer reverse arcs of the trailer, forward moves."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.core.inverse import (
    admissible_virtual_steer,
    intermediate_virtual_steer,
    rear_speed_for_trailer_speed,
    steer_for_virtual,
)
from stack.core.kinematics import state_from_trailer, trailer_axle, trailer_speed
from stack.core.rig import hold, hold_rollout
from stack.core.vehicle import VehicleParams
from stack.planning.primitives import drive, forward_rollout, reverse_rollout, virtual_command, virtual_steer_set

P = VehicleParams()
L_T = P.trailer_wheelbase
HITCHES_DEG = np.arange(-40.0, 41.0, 5.0)  # where the admissible range is non-empty (it closes near 49 deg)
DT, STEPS, SPEED = 0.1, 10, 1.0  # the planner's defaults: 1 m of trailer travel per primitive

# Largest deviation of the trailer axle from its nominal arc over HITCHES_DEG x 7 steers, measured:
# 4.65 mm per 1 m primitive at dt = 0.1 s (the zero-order hold lets the virtual steer drift within a
# sample); 2.32 mm at dt = 0.05 s. Holding the start's (v_r, delta_f) instead, as the paper does, gives
# 29.5 mm. The bound keeps a 50 % margin on the measurement.
ARC_DEVIATION_BOUND = 0.007


def _start(hitch_deg: float) -> np.ndarray:
    return state_from_trailer(1.0, 2.0, 0.4, math.radians(hitch_deg), P)


def _arc_deviation(x: np.ndarray, delta_t: float) -> float:
    """Max distance of the trailer axle from the arc of radius L_T / tan(delta_T) tangent at its start."""
    tr = trailer_axle(x, P)
    t0, th0 = tr[0], x[0, 3]
    normal = np.array([-math.sin(th0), math.cos(th0)])
    if abs(delta_t) < 1e-12:
        return float(np.abs((tr - t0) @ normal).max())
    radius = L_T / math.tan(delta_t)
    centre = t0 + radius * normal
    return float(np.abs(np.hypot(*(tr - centre).T) - abs(radius)).max())


def _worst_deviation(dt: float, steps: int) -> float:
    worst = 0.0
    for hd in HITCHES_DEG:
        x0 = _start(hd)
        steers = virtual_steer_set(x0[2] - x0[3], 7, P)
        roll = reverse_rollout(x0, steers, SPEED, dt, steps, P)
        assert roll.feasible.all()
        worst = max(worst, max(_arc_deviation(roll.x[i], d) for i, d in enumerate(steers)))
    return worst


def test_reverse_primitives_keep_the_trailer_on_its_arc():
    assert _worst_deviation(DT, STEPS) < ARC_DEVIATION_BOUND


def test_arc_deviation_is_a_discretisation_effect_and_remapping_beats_constant_inputs():
    coarse = _worst_deviation(DT, STEPS)
    fine = _worst_deviation(DT / 2, 2 * STEPS)
    assert fine < 0.6 * coarse  # measured 0.50x: first order in dt, so it is the hold, not a model error
    naive = 0.0
    for hd in HITCHES_DEG:  # the paper's primitive: (v_r, delta_f) fixed from the start over the whole step
        x0 = _start(hd)
        h0 = x0[2] - x0[3]
        steers = virtual_steer_set(h0, 7, P)
        u = np.stack((rear_speed_for_trailer_speed(-SPEED, h0, steers), steer_for_virtual(h0, steers, P)), -1)
        xs = hold_rollout(x0, u, DT, STEPS, P).swapaxes(0, 1)
        naive = max(naive, max(_arc_deviation(xs[i], d) for i, d in enumerate(steers)))
    assert coarse < 0.25 * naive  # measured 4.65 mm vs 29.5 mm


def test_trailer_heading_turns_at_the_arc_rate():
    """Reversing a distance s along radius R turns the trailer by -s / R (its travel runs opposite its yaw)."""
    for hd in (-30.0, 0.0, 25.0):
        x0 = _start(hd)
        steers = virtual_steer_set(x0[2] - x0[3], 7, P)
        roll = reverse_rollout(x0, steers, SPEED, DT, STEPS, P)
        turned = roll.x[:, -1, 3] - roll.x[:, 0, 3]
        np.testing.assert_allclose(turned, -SPEED * DT * STEPS * np.tan(steers) / L_T, atol=0.01)


def test_reverse_primitives_drive_the_trailer_backwards_at_the_set_speed():
    x0 = _start(20.0)
    steers = virtual_steer_set(x0[2] - x0[3], 7, P)
    roll = reverse_rollout(x0, steers, SPEED, DT, STEPS, P)
    assert roll.x.shape == (7, STEPS + 1, 4) and roll.u.shape == (7, STEPS, 2)
    assert np.all(roll.gear == -1)
    np.testing.assert_array_equal(roll.x[:, 0], np.broadcast_to(x0, (7, 4)))
    # Eq. (9) re-applied at every sample: the trailer speed at each sample start is exactly -SPEED.
    v_t = trailer_speed(roll.x[:, :-1, 2], roll.x[:, :-1, 3], roll.u[..., 0], roll.u[..., 1], P)
    np.testing.assert_allclose(v_t, -SPEED, atol=1e-12)
    assert np.all(np.abs(roll.u[..., 1]) <= P.max_steer + 1e-12)
    # The inputs really are the ones integrated: re-integrating them reproduces the states.
    x = roll.x[:, 0]
    for k in range(STEPS):
        x = hold(x, roll.u[:, k], DT, P)
    np.testing.assert_allclose(x, roll.x[:, -1], atol=1e-12)
    travel = np.hypot(*np.diff(trailer_axle(roll.x, P), axis=1).T).sum(axis=0)
    np.testing.assert_allclose(travel, SPEED * DT * STEPS, rtol=0.01)


@pytest.mark.parametrize("count", [3, 5, 7, 9])
@pytest.mark.parametrize("hitch_deg", [-35.0, 0.0, 12.0, 40.0])
def test_steer_set_has_both_extremes_and_the_middle(count, hitch_deg):
    h = math.radians(hitch_deg)
    lo, hi = admissible_virtual_steer(h, P)
    steers = virtual_steer_set(h, count, P)
    assert len(steers) == count
    assert steers[0] == pytest.approx(hi, abs=1e-12) and steers[-1] == pytest.approx(lo, abs=1e-12)
    assert steers[count // 2] == pytest.approx(intermediate_virtual_steer(h, P), abs=1e-12)
    assert np.all(np.diff(steers) < 0)  # distinct, left to right
    assert np.all(np.abs(steers) <= P.max_virtual_steer + 1e-12)


def test_steer_set_is_empty_where_no_virtual_steer_is_admissible():
    for hd in (55.0, -55.0, 59.0):
        lo, hi = admissible_virtual_steer(math.radians(hd), P)
        assert lo > hi
        assert len(virtual_steer_set(math.radians(hd), 7, P)) == 0


def test_infeasible_steer_is_flagged():
    """A virtual steer outside the realisable band needs more front steer than the car has."""
    x0 = _start(0.0)
    lo, hi = admissible_virtual_steer(0.0, P)  # the band at zero hitch is about +-0.357 rad
    roll = reverse_rollout(x0, np.array([0.0, 0.9 * hi, hi + 0.1, lo - 0.1]), SPEED, DT, STEPS, P)
    assert roll.feasible.tolist() == [True, True, False, False]
    assert np.all(np.abs(roll.u[..., 1]) <= P.max_steer + 1e-12)  # clipped, never beyond the limit


def test_forward_primitives_have_positive_speed_and_move_ahead():
    x0 = _start(10.0)
    roll = forward_rollout(x0, 7, SPEED, DT, STEPS, P)
    assert np.all(roll.u[..., 0] > 0.0) and np.all(roll.gear == 1) and roll.feasible.all()
    assert roll.steer[0] == pytest.approx(P.max_steer) and roll.steer[-1] == pytest.approx(-P.max_steer)
    assert np.all(np.abs(roll.u[..., 1]) <= P.max_steer + 1e-12)
    step = roll.x[:, 1:, :2] - roll.x[:, :-1, :2]
    heading = np.stack((np.cos(roll.x[:, :-1, 2]), np.sin(roll.x[:, :-1, 2])), axis=-1)
    assert np.all(np.sum(step * heading, axis=-1) > 0.0)  # the rear axle moves along the car's heading
    x = roll.x[:, 0]
    for k in range(STEPS):
        x = hold(x, roll.u[:, k], DT, P)
    np.testing.assert_allclose(x, roll.x[:, -1], atol=1e-12)


def test_drive_is_the_one_sample_loop_inactive_rollouts_stand_and_are_not_judged():
    """The loop reverse, forward and goal-connection rollouts share: an inactive rollout gets zero rear
    speed (so it stands), and its steer, however far past the limit, does not make it infeasible."""
    x0 = _start(0.0)
    delta_t = np.array([0.2, 1.4, 1.4])  # 1.4 rad of virtual steer needs far more than max_steer
    active = np.array([True, True, False])
    xs, us, feasible = drive(x0, 3, STEPS, DT, lambda k, x: virtual_command(x, -SPEED, delta_t, active, P), P)
    assert feasible.tolist() == [True, False, True]
    assert np.all(np.abs(us[..., 1]) <= P.max_steer)  # clipped for every rollout
    np.testing.assert_array_equal(xs[2], np.broadcast_to(x0, (STEPS + 1, 4)))  # the inactive one stood still
    assert np.all(us[2, :, 0] == 0.0) and np.all(us[:2, :, 0] < 0.0)
    # The reverse primitives are exactly this loop with every rollout active.
    roll = reverse_rollout(x0, delta_t[:1], SPEED, DT, STEPS, P)
    np.testing.assert_allclose(roll.x[0], xs[0], rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(roll.u[0], us[0], rtol=0.0, atol=1e-12)


def test_virtual_steer_set_is_linspace_over_the_admissible_range_number_for_number():
    from stack.core.inverse import admissible_virtual_steer

    rng = np.random.default_rng(5)
    for hitch in rng.uniform(-0.9, 0.9, 200):
        lo, hi = admissible_virtual_steer(hitch, P)
        for count in (1, 2, 3, 5, 7):
            got = virtual_steer_set(hitch, count, P)
            expected = np.linspace(hi, lo, count) if lo <= hi else np.zeros(0)
            np.testing.assert_array_equal(got, expected)
