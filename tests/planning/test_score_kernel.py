"""The fused scoring of a node's children (stack.planning.score_kernel) against the array forms it fuses."""

from __future__ import annotations

import math

import numpy as np

from stack.core.angles import wrap_angle
from stack.core.cells import cell_lookup
from stack.core.config import Goal, GoalTolerance, PlannerConfig
from stack.core.goal import in_goal
from stack.core.kinematics import state_from_trailer, trailer_axle
from stack.core.vehicle import VehicleParams
from stack.planning.cost import cost_to_come, cost_weights, proximity_cost
from stack.planning.goal_test import GoalTest, precise_goal
from stack.planning.node import cell_keys, cell_resolutions
from stack.planning.score_kernel import score_children

P = VehicleParams(hitch_offset=0.9, trailer_wheelbase=3.1)
CFG = PlannerConfig(clearance_target=0.3)
COST2D = np.arange(12 * 15, dtype=float).reshape(12, 15)  # x in [-1, 0.5), y in [-1.5, -0.3): some children off it


def test_score_children_is_cost_axle_cell_and_goal_test_of_each_child():
    rng = np.random.default_rng(8)
    goal = precise_goal(Goal(0.5, -0.2, math.radians(178.0), GoalTolerance(0.3, math.radians(5.0))), CFG)
    region = GoalTest(goal, None, 0.1, 1, P).region
    poses = np.stack([rng.normal(0.5, 0.15, 500), rng.normal(-0.2, 0.15, 500),
                      rng.normal(goal.yaw, math.radians(3.0), 500), rng.uniform(-0.7, 0.7, 500)], axis=-1)
    ends = np.stack([state_from_trailer(*pose, P) for pose in poses])
    steer, gear = rng.uniform(-0.5, 0.5, 500), rng.choice(np.array([-1, 1], dtype=np.int8), 500)
    clearance = np.concatenate((rng.uniform(-0.1, 0.6, 499), [-np.inf]))
    for parent_gear in (-1, 0, 1):
        g, axle, cells, at_goal, h2d = score_children(ends, steer, gear, clearance, 3.0, parent_gear, 0.2,
                                                      cost_weights(CFG), P.hitch_offset, P.trailer_wheelbase,
                                                      cell_resolutions(CFG), region, COST2D, -1.0, -1.5, 0.1)
        np.testing.assert_array_equal(g, cost_to_come(3.0, parent_gear, 0.2, steer, gear, CFG)
                                      + proximity_cost(clearance, CFG))
    np.testing.assert_allclose(axle, trailer_axle(ends, P), rtol=0.0, atol=1e-12)
    t = trailer_axle(ends, P)
    bins = np.floor(np.stack((t[:, 0] / CFG.xy_resolution, t[:, 1] / CFG.xy_resolution,
                              wrap_angle(ends[:, 3]) / CFG.yaw_resolution,
                              wrap_angle(ends[:, 2] - ends[:, 3]) / CFG.hitch_resolution), axis=-1)).astype(int)
    np.testing.assert_array_equal(cells, bins)
    assert [tuple(c) for c in cells.tolist()] == cell_keys(ends, CFG, P)
    np.testing.assert_array_equal(at_goal, in_goal(ends, goal, P))
    np.testing.assert_array_equal(h2d, cell_lookup(COST2D, (-1.0, -1.5), 0.1, t, np.inf))
    assert np.isinf(h2d).any() and np.isfinite(h2d).any()
    assert 0.05 < at_goal.mean() < 0.95


def test_proximity_cost_rises_quadratically_to_its_weight_at_contact():
    c = proximity_cost(np.array([0.3, 0.6, 0.15, 0.0, -1.0]), CFG)
    step, weight = CFG.step_length, CFG.clearance_weight
    np.testing.assert_allclose(c, [0.0, 0.0, weight * step * 0.25, weight * step, weight * step], rtol=0, atol=1e-15)
    assert np.all(proximity_cost(np.array([0.0, 1.0]), PlannerConfig(clearance_target=0.0)) == 0.0)
