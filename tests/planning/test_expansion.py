"""Node expansion (stack.planning.expansion) and the closed-set cell (stack.planning.node)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from stack.core.config import PlannerConfig
from stack.core.geometry import box_polygon
from stack.core.kinematics import state_from_trailer
from stack.core.map_context import MapContext
from stack.core.vehicle import VehicleParams
from stack.core.world import World
from stack.planning import clearance_cap
from stack.planning.assemble import ExploredLog
from stack.planning.expansion import expand, primitive_steps
from stack.planning.node import cell_key
from stack.planning.safety import SafetyChecker

P = VehicleParams()
CFG = PlannerConfig()
X0 = state_from_trailer(0.0, 0.0, 0.0, 0.0, P)


def _safety(obstacles=()) -> SafetyChecker:
    world = World.build((-20.0, -10.0, 20.0, 10.0), list(obstacles), 0.1)
    return SafetyChecker.build(MapContext.build(world, P, clearance_cap(P, CFG)), CFG)


def test_primitive_steps_cover_the_step_length():
    assert primitive_steps(CFG) == 10  # 1 m at 1 m/s, 0.1 s samples
    assert primitive_steps(dataclasses.replace(CFG, step_length=0.01)) == 1


def test_reverse_only_expansion_in_the_open():
    log = ExploredLog(P)
    branches = list(expand(X0, CFG, P, _safety(), log))
    assert len(branches) == 1 and log.count == CFG.primitives
    b, clearance = branches[0]
    assert clearance.shape == (CFG.primitives,) and np.all(clearance > 0.0)
    assert b.x.shape == (CFG.primitives, 11, 4) and b.u.shape == (CFG.primitives, 10, 2)
    assert np.all(b.gear == -1) and np.all(b.u[..., 0] < 0.0)
    np.testing.assert_array_equal(b.x[:, 0], np.broadcast_to(X0, (CFG.primitives, 4)))
    assert not log.tree().collided.any()


def test_forward_gear_comes_after_reverse_and_only_when_asked():
    cfg = dataclasses.replace(CFG, allow_forward=True)
    log = ExploredLog(P)
    gen = expand(X0, cfg, P, _safety(), log)
    first, _ = next(gen)
    assert np.all(first.gear == -1) and log.count == cfg.primitives  # forward not simulated yet
    second, _ = next(gen)
    assert np.all(second.gear == 1) and np.all(second.u[..., 0] > 0.0) and log.count == 2 * cfg.primitives


def test_unsafe_branches_are_vetoed_and_logged_as_such():
    # A post behind the trailer's rear right corner: the two arcs that swing the rear into it (measured
    # clearance -0.036 and -0.051 m) are vetoed; the next one keeps 0.032 m, more than the 0.02 m margin.
    post = box_polygon(-2.0, -1.3, 0.4, 0.4, 0.0)
    log = ExploredLog(P)
    ((b, clearance),) = expand(X0, CFG, P, _safety([post]), log)
    assert clearance.shape == (5,)
    assert log.count == CFG.primitives
    assert log.tree().collided.tolist() == [False] * 5 + [True] * 2
    assert len(b.steer) == 5 and np.all(b.steer > -0.2)  # the sharpest right-hand (negative) steers went


def test_a_folded_hitch_has_no_branches_and_logs_nothing():
    folded = state_from_trailer(0.0, 0.0, 0.0, math.radians(55.0), P)  # no admissible virtual steer
    log = ExploredLog(P)
    assert list(expand(folded, CFG, P, _safety(), log)) == [] and log.count == 0


def test_cell_key_bins_axle_position_yaw_and_hitch():
    a = cell_key(state_from_trailer(0.01, 0.01, 0.01, 0.01, P), CFG, P)
    assert a == (0, 0, 0, 0)
    assert cell_key(state_from_trailer(0.29, 0.29, math.radians(4.9), math.radians(4.9), P), CFG, P) == a
    assert cell_key(state_from_trailer(0.31, 0.15, 0.0, 0.0, P), CFG, P)[0] == 1
    assert cell_key(state_from_trailer(0.15, 0.15, math.radians(-1.0), 0.0, P), CFG, P)[2] == -1
    assert cell_key(state_from_trailer(0.15, 0.15, 0.0, math.radians(-1.0), P), CFG, P)[3] == -1
    # The trailer yaw wraps: +180 deg and -180 deg are the same cell.
    assert (cell_key(state_from_trailer(0.15, 0.15, math.pi, 0.0, P), CFG, P)
            == cell_key(state_from_trailer(0.15, 0.15, -math.pi, 0.0, P), CFG, P))
