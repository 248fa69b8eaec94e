"""Predictions of moving obstacles over the tracker's horizon, and the rig's gaps to them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.control.prediction import FAR, NEAREST_PER_BODY, MovingPrediction, gaps_to_moving, nearest_discs, slots_for
from stack.core.footprint import body_point_gaps
from stack.core.geometry import box_polygon
from stack.core.moving import MovingObstacle
from stack.core.vehicle import VehicleParams

P = VehicleParams()
# Walks +x at 1 m/s for 4 s, then turns to walk +y.
WALKER = MovingObstacle.build("walker", box_polygon(0.0, 0.0, 0.5, 0.5, 0.0),
                              [(0.0, 0.0, 0.0, 0.0), (4.0, 4.0, 0.0, 0.0), (8.0, 4.0, 4.0, math.pi / 2)])
CAR = MovingObstacle.build("car", box_polygon(0.0, 0.0, 4.5, 1.8, 0.0), [(0.0, 10.0, 0.0, 0.0)])


def test_exact_prediction_reads_the_trajectory_for_every_disc():
    pred = MovingPrediction((WALKER, CAR), "exact", clearance=0.5, period=0.1)
    (walker, walker_r), (car, car_r) = WALKER.discs(), CAR.discs()
    discs = pred.discs(0.0, np.array([0.0, 2.0, 6.0]))
    assert discs.shape == (3, len(walker) + len(car), 3)
    # The walker's discs about its frame at (0, 0), (2, 0), then at (4, 2) turned by 45 degrees.
    np.testing.assert_allclose(discs[:, :len(walker), :2].mean(axis=1), [[0.0, 0.0], [2.0, 0.0], [4.0, 2.0]],
                               atol=1e-12)
    np.testing.assert_allclose(discs[0, :len(walker), 2], walker_r + 0.5)
    np.testing.assert_allclose(discs[0, len(walker):, :2], car + [10.0, 0.0])
    np.testing.assert_allclose(discs[0, len(walker):, 2], car_r + 0.5)


def test_every_moving_scenario_shares_one_slot_count():
    assert slots_for(()) == 0
    assert slots_for((WALKER,)) == slots_for((WALKER, CAR, CAR, CAR)) == NEAREST_PER_BODY


def test_each_body_keeps_its_own_nearest_discs_and_pads_with_far_ones():
    rng = np.random.default_rng(3)
    gaps = rng.uniform(0.0, 10.0, (4, 2, 6))
    discs = rng.uniform(-5.0, 5.0, (4, 6, 3))
    kept, kept_gaps = nearest_discs(gaps, discs, 3)
    assert kept.shape == (4, 2, 3, 3) and kept_gaps.shape == (4, 2, 3)
    for t in range(4):
        for body in range(2):
            nearest = np.argsort(gaps[t, body])[:3]  # by gap, as `order` sorts the kept ones
            order = np.argsort(kept_gaps[t, body])
            np.testing.assert_array_equal(kept_gaps[t, body, order], gaps[t, body, nearest])
            np.testing.assert_array_equal(kept[t, body, order], discs[t, nearest])
    few, few_gaps = nearest_discs(gaps[:, :, :2], discs[:, :2], 3)
    np.testing.assert_allclose(few[:, :, :2], np.broadcast_to(discs[:, None, :2], (4, 2, 2, 3)))
    assert np.all(few[:, :, 2, :2] == FAR) and np.all(few[:, :, 2, 2] == 0.0) and np.all(few_gaps[:, :, 2] == FAR)
    assert np.all(nearest_discs(gaps[:, :, :0], discs[:, :0], 2)[0][..., :2] == FAR)


def test_constant_velocity_extrapolates_what_it_saw_and_misses_the_turn():
    pred = MovingPrediction((WALKER,), "constant_velocity", clearance=0.0, period=0.1)
    at = np.array([2.0, 3.0, 6.0])
    n = len(WALKER.discs()[0])
    seen = pred.discs(2.0, at)[:, :n, :2].mean(axis=1)
    np.testing.assert_allclose(seen, [[2.0, 0.0], [3.0, 0.0], [6.0, 0.0]], atol=1e-12)
    exact = MovingPrediction((WALKER,), "exact", 0.0, 0.1).discs(2.0, at)[:, :n, :2].mean(axis=1)
    assert np.linalg.norm(exact[-1] - [6.0, 0.0]) > 2.0  # the walker turned at t = 4


def test_an_unknown_prediction_is_refused():
    with pytest.raises(ValueError, match="constant_velocity"):
        MovingPrediction((WALKER,), "psychic", 0.5, 0.1)


def test_gaps_are_each_bodys_point_gap_minus_the_discs_reach():
    states = np.array([[1.0, 2.0, 0.4, 0.1], [-3.0, 0.5, -2.0, -1.4]])
    discs = np.array([[[3.0, -1.0, 0.7], [FAR, FAR, 0.0]], [[0.0, 0.0, 0.2], [1.0, 1.0, 0.3]]])
    got = gaps_to_moving(states, discs, P)
    assert got.shape == (2, 2, 2)
    for t in range(2):
        for j in range(2):
            want = np.array(body_point_gaps(*states[t], *discs[t, j, :2], P)) - discs[t, j, 2]
            np.testing.assert_allclose(got[t, :, j], want)
