"""Hard safety checks (stack.planning.safety) and the reverse goal connection (stack.planning.shot)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from stack.core.config import Goal, GoalTolerance, PlannerConfig
from stack.core.footprint import self_overlap
from stack.core.geometry import box_polygon
from stack.core.goal import goal_errors
from stack.core.inverse import admissible_virtual_steer, steer_for_virtual
from stack.core.kinematics import rates, state_from_trailer, trailer_axle
from stack.core.map_context import MapContext
from stack.core.rig import hold
from stack.core.vehicle import VehicleParams
from stack.core.world import World
from stack.planning import clearance_cap
from stack.planning.safety import SafetyChecker
from stack.planning.shot import goal_shot, shot_due, shot_radii, steady_hitch

P = VehicleParams()
OPEN = World.build((-40.0, -40.0, 40.0, 40.0), [], 0.1)
MARGIN = 0.02


def _checker(world: World = OPEN, p: VehicleParams = P, margin: float = MARGIN) -> SafetyChecker:
    cfg = PlannerConfig(safety_margin=margin)
    return SafetyChecker.build(MapContext.build(world, p, clearance_cap(p, cfg)), cfg)


def _line(x_t0: float, x_t1: float, n: int, hitch_deg: float = 0.0, p: VehicleParams = P) -> np.ndarray:
    """States ``[n, 4]`` with the trailer axle on y = 0 from x_t0 to x_t1, yaw 0."""
    return np.stack([state_from_trailer(x, 0.0, 0.0, math.radians(hitch_deg), p) for x in np.linspace(x_t0, x_t1, n)])


# --- SafetyChecker.safe ------------------------------------------------------------------------------------

def test_hitch_beyond_the_limit_is_rejected():
    # With the default bodies the car and trailer touch at about 55.5 deg, before the 60 deg limit, so the
    # hitch limit is tested on a rig limited to 40 deg where the bodies are still 0.13 m apart at 45 deg.
    p = dataclasses.replace(P, max_hitch=math.radians(40.0))
    checker = _checker(p=p)
    ok = _line(0.0, 1.0, 5, 39.0, p)
    bad = _line(0.0, 1.0, 5, 41.0, p)
    assert not self_overlap(bad, p).any()  # so only the hitch limit can reject it
    one_bad = ok.copy()
    one_bad[3] = bad[3]
    assert checker.safe(np.stack((ok, bad, one_bad))).tolist() == [True, False, False]


def test_self_overlap_is_rejected_even_within_the_hitch_limit():
    p = dataclasses.replace(P, max_hitch=math.radians(90.0))
    checker = _checker(p=p)
    folded = _line(0.0, 1.0, 3, 70.0, p)
    assert self_overlap(folded, p).all()
    assert checker.safe(np.stack((_line(0.0, 1.0, 3, 50.0, p), folded))).tolist() == [True, False]
    # The default rig: 57 deg is inside max_hitch (60) but past the contact at 55.5 deg.
    near, over = _line(0.0, 1.0, 3, 54.0), _line(0.0, 1.0, 3, 57.0)
    assert self_overlap(over, P).all() and not self_overlap(near, P).any()
    assert _checker().safe(np.stack((near, over))).tolist() == [True, False]


def test_pose_overlapping_an_obstacle_is_rejected():
    post = box_polygon(0.5, 1.6, 0.4, 0.4, 0.0)  # beside the trailer (half width 1.0): from y = 1.4
    world = World.build(OPEN.bounds, [post], 0.1)
    checker = _checker(world)
    # On y = 0 the trailer's side (y = 1.0) is 0.4 m from the post; shift the whole rig sideways.
    far = _line(0.0, 0.5, 3) + np.array([0.0, -1.0, 0.0, 0.0])  # 1.4 m clear
    clear_by_a_bit = _line(0.0, 0.5, 3) + np.array([0.0, 0.39, 0.0, 0.0])  # 0.01 m clear, inside the margin
    hit = _line(0.0, 0.5, 3) + np.array([0.0, 0.6, 0.0, 0.0])  # trailer side at y = 1.6: 0.2 m into the post
    fp = checker.footprint
    assert fp.clearance(hit).min() < 0.0 and fp.clearance(far).min() > MARGIN
    assert fp.clearance(clear_by_a_bit).min() == pytest.approx(0.01, abs=1e-9)
    assert checker.safe(np.stack((far, hit, clear_by_a_bit))).tolist() == [True, False, False]
    # Zero margin accepts the 1 cm gap: the margin, not the geometry, rejected it above.
    assert _checker(world, margin=0.0).safe(clear_by_a_bit[None]).tolist() == [True]


def test_the_map_edge_counts_as_an_obstacle():
    world = World.build((-3.0, -5.0, 20.0, 5.0), [], 0.1)
    checker = _checker(world)
    inside = _line(0.0, 1.0, 3)
    over_edge = _line(-2.5, -1.5, 3)  # the trailer's rear face (1 m behind its axle) leaves x = -3
    assert checker.safe(np.stack((inside, over_edge))).tolist() == [True, False]


# --- SafetyChecker.recheck ---------------------------------------------------------------------------------

def test_recheck_catches_an_obstacle_clipped_between_samples():
    """Two samples 10 m apart, both clear; a 0.1 m wall lies across the straight reverse between them.

    The rig spans 1 m behind the trailer axle to 7.65 m ahead of it, so a wall at 1.5 m behind the first
    sample is behind the rig at sample 0 and ahead of it (by 0.85 m) at sample 1.
    """
    wall = box_polygon(-1.55, 0.0, 0.1, 6.0, 0.0)  # x -1.6..-1.5, across the lane
    world = World.build((-30.0, -10.0, 20.0, 10.0), [wall], 0.1)
    checker = _checker(world)
    dt, v_r = 10.0, -1.0
    x0 = state_from_trailer(0.0, 0.0, 0.0, 0.0, P)
    u = np.array([[v_r, 0.0], [0.0, 0.0]])
    x1 = hold(x0, u[0], dt, P)
    x = np.stack((x0, x1))
    assert trailer_axle(x1, P)[0] == pytest.approx(-10.0)
    assert checker.footprint.clearance(x).min() > MARGIN  # every sample is clear
    assert checker.safe(x[None]).tolist() == [True]
    assert checker.recheck(x, u, dt, 1)  # one sub-step only looks at the samples: fooled
    assert not checker.recheck(x, u, dt, 5)  # 2 m sub-steps land a body on the wall
    # Without the wall the same path passes the fine re-check, so the wall is what failed it.
    assert _checker(World.build(world.bounds, [], 0.1)).recheck(x, u, dt, 5)


# --- shot: steady hitch, radii, goal connection --------------------------------------------------------------

@pytest.mark.parametrize("delta_t", [-0.4, -0.1, 0.0, 0.2, 0.45])
def test_steady_hitch_is_a_fixed_point(delta_t):
    h = steady_hitch(delta_t, P)
    psi2 = 0.3
    d_f = steer_for_virtual(h, delta_t, P)
    _, _, dpsi1, dpsi2 = rates(psi2 + h, psi2, -1.0, d_f, P)
    assert dpsi1 == pytest.approx(dpsi2, abs=1e-12)
    assert math.copysign(1.0, h) == math.copysign(1.0, delta_t) or delta_t == 0.0


def test_shot_radii_turns_the_car_can_follow():
    r_safe, r_tight = shot_radii(P, 0.95)
    r_min = P.trailer_wheelbase / math.tan(P.max_virtual_steer)
    assert r_safe > r_tight >= r_min  # measured 11.12 m and 7.64 m against the 4.93 m bound
    # At the hitch the safe turn settles to, a straight (zero virtual steer) is still realisable.
    h = steady_hitch(math.atan(P.trailer_wheelbase / r_safe), P)
    lo, hi = admissible_virtual_steer(h, P)
    assert lo <= 0.0 <= hi
    # At fraction 1 the safe turn sits exactly on the edge of that condition.
    r_edge = shot_radii(P, 1.0)[0]
    h_edge = steady_hitch(math.atan(P.trailer_wheelbase / r_edge), P)
    assert admissible_virtual_steer(h_edge, P)[0] == pytest.approx(0.0, abs=1e-6)
    assert shot_radii(P, 0.5)[0] > r_safe  # a smaller fraction turns wider


GOAL = Goal(0.0, 0.0, math.pi / 2, GoalTolerance(0.1, math.radians(2.0)))


def _shot(x0, world=OPEN):
    return goal_shot(x0, GOAL, shot_radii(P, 0.95), 1.0, 0.1, _checker(world), P)


def _assert_good_shot(shot, x0):
    x, u = shot
    assert x.shape == (len(u) + 1, 4)
    np.testing.assert_array_equal(x[0], x0)
    pos, yaw = goal_errors(x[-1], GOAL, P)
    assert pos <= 0.1 and yaw <= math.radians(2.0)
    assert np.all(u[:, 0] < 0.0) and np.all(np.abs(u[:, 1]) <= P.max_steer + 1e-12)
    xs = x[0]
    for k in range(len(u)):  # the returned inputs reproduce the returned states
        xs = hold(xs, u[k], 0.1, P)
        np.testing.assert_allclose(xs, x[k + 1], atol=1e-12)
    assert np.all(np.abs(x[:, 2] - x[:, 3]) <= P.max_hitch)


def test_goal_shot_straight_back():
    x0 = state_from_trailer(0.0, 6.0, math.pi / 2, 0.0, P)  # 6 m straight above the bay, lined up
    shot = _shot(x0)
    assert shot is not None
    _assert_good_shot(shot, x0)
    travel = np.hypot(*np.diff(trailer_axle(shot[0], P), axis=0).T).sum()
    assert travel == pytest.approx(6.0, abs=0.05)


def test_goal_shot_with_a_turn():
    x0 = state_from_trailer(12.0, 8.0, 0.0, 0.0, P)  # in an aisle, trailer pointing along it
    shot = _shot(x0)
    assert shot is not None
    _assert_good_shot(shot, x0)


def test_goal_shot_refuses_blocked_and_backwards_connections():
    x0 = state_from_trailer(0.0, 6.0, math.pi / 2, 0.0, P)
    block = box_polygon(0.0, 3.0, 3.0, 0.3, 0.0)  # across the straight line back
    assert _shot(x0, World.build(OPEN.bounds, [block], 0.1)) is None
    # Goal ahead of the trailer: reversing there needs a loop longer than distance + half a turn.
    ahead = state_from_trailer(0.0, -6.0, math.pi / 2, 0.0, P)
    assert _shot(ahead) is None


# --- shot_due: when the search tries a connection ------------------------------------------------------------

@pytest.mark.parametrize("every, fires", [
    (1, list(range(1, 13))),  # every expansion (the old `% shot_every == 1` never fired for 1)
    (3, [1, 4, 7, 10]),
    (10, [1, 11]),  # as before for shot_every >= 2: the 1st, 11th, 21st, ...
])
def test_shot_every_n_fires_at_every_nth_expansion_from_the_first(every, fires):
    cfg = PlannerConfig(shot_every=every, shot_radius=5.0)
    assert [e for e in range(1, 13) if shot_due(e, 50.0, cfg)] == fires


def test_within_the_shot_radius_every_expansion_shoots():
    cfg = PlannerConfig(shot_every=1000, shot_radius=5.0)
    assert all(shot_due(e, 4.9, cfg) for e in range(1, 50))
    assert not shot_due(2, 5.0, cfg)  # the radius is exclusive


def test_the_early_skip_by_the_shortest_word_changes_no_connection():
    from stack.planning.shot import shot_lengths

    radii = shot_radii(P, 0.95)
    rng = np.random.default_rng(11)
    checker, found = _checker(), 0
    for _ in range(60):
        x0 = state_from_trailer(rng.uniform(-6, 6), rng.uniform(4, 14), rng.uniform(1.0, 2.1), rng.uniform(-0.2, 0.2), P)
        plain = goal_shot(x0, GOAL, radii, 1.0, 0.1, checker, P)
        skipped = goal_shot(x0, GOAL, radii, 1.0, 0.1, checker, P, shortest=shot_lengths(radii))
        assert (plain is None) == (skipped is None)
        if plain is not None:
            found += 1
            np.testing.assert_array_equal(plain[0], skipped[0])
    assert 10 < found < 50  # both outcomes well represented
