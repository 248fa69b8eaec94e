"""The NMPC tracker and moving obstacles: it keeps its clearance from them, waits for them, and drives on."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.control import NmpcTracker
from stack.control.demo import straight_reverse
from stack.core.config import ControllerConfig
from stack.core.geometry import box_polygon
from stack.core.obstacle_index import ObstacleIndex
from stack.core.kinematics import trailer_axle
from stack.core.moving import MovingObstacle, moving_clearances
from stack.core.vehicle import VehicleParams
from stack.core.world import World

P = VehicleParams()
CFG = ControllerConfig()
# Stands across the straight reverse path, 5 m behind the trailer's rear, until t = 5 s; then walks off to the
# side at 2 m/s.
PEDESTRIAN = MovingObstacle.build("pedestrian", box_polygon(0.0, 0.0, 0.5, 0.6, 0.0),
                                  [(5.0, -6.0, 0.0, math.pi / 2), (10.0, -6.0, 10.0, math.pi / 2)])
DURATION = 16.0


@pytest.fixture(scope="module")
def runs(run_loop, Disturbance):
    ref = straight_reverse(P, duration=12.0)
    field = ObstacleIndex.build(World.build((-30, -8, 8, 8), [], 0.1))
    out = {}
    for name, moving in (("seeing", (PEDESTRIAN,)), ("blind", ())):
        ctrl = NmpcTracker(ref, P, CFG, field, moving=moving)
        run = run_loop(ctrl, ref, P, Disturbance(), duration=DURATION)
        distance = np.array([moving_clearances(x, P, (PEDESTRIAN,), t)[0] for t, x in zip(run.t, run.x)])
        out[name] = (run, distance)
    return out


def test_the_tracker_keeps_its_clearance_from_a_pedestrian_in_its_way(runs):
    run, distance = runs["seeing"]
    assert not run.failed.any()
    # Measured 0.57 m (the clearance is 0.5 m); the issue allows 5 cm less.
    assert distance.min() >= CFG.moving_clearance - 0.05, distance.min()


def test_a_blind_tracker_runs_the_pedestrian_down(runs):
    _, distance = runs["blind"]
    assert distance.min() < 0.0


def test_it_waits_at_rest_while_the_way_is_blocked_and_then_drives_on_past_where_they_stood(runs):
    run, _ = runs["seeing"]
    # Measured: at rest from 1.1 s to 2.6 s, the time it takes to arrive just after the pedestrian has left (the
    # prediction is exact, and the check is in space and time); the blind run never stops on the way.
    waiting = np.abs(run.u[:, 0]) < 0.05
    before = run.t[:-1] < 5.0
    assert np.count_nonzero(waiting & before) * 0.1 >= 1.0
    blind = runs["blind"][0]
    assert not np.any(np.abs(blind.u[before, 0]) < 0.05)
    # Past the pedestrian's spot (x = -6) by the end, and near the path's end (x = -12 for the trailer axle).
    assert trailer_axle(run.x[-1], P)[0] < -11.0


def test_a_problem_built_for_other_moving_obstacles_is_refused(runs):
    from stack.control.nmpc import build_tracker_problem

    problem = build_tracker_problem(P, CFG, clearance=True, moving_slots=0)
    field = ObstacleIndex.build(World.build((-30, -8, 8, 8), [], 0.1))
    with pytest.raises(ValueError, match="moving-obstacle discs"):
        NmpcTracker(straight_reverse(P), P, CFG, field, problem=problem, moving=(PEDESTRIAN,))


def test_moving_obstacles_need_the_clearance_rows():
    with pytest.raises(ValueError, match="clearance rows"):
        NmpcTracker(straight_reverse(P), P, CFG, None, moving=(PEDESTRIAN,))


def test_the_rows_at_the_guess_are_those_of_g_and_keep_each_bodys_nearest_discs(recorder):
    """A car (more discs than a body has slots) alongside the rig: the slacks lifted from the joined rows are those a
    full evaluation of the rows asks for, and each body's slots hold its nearest discs."""
    import casadi as ca

    from stack.control.prediction import gaps_to_moving, nearest_discs

    cfg = ControllerConfig(solver="rti", horizon=12, compiled=False)
    car = MovingObstacle.build("car", box_polygon(0.0, 0.0, 4.5, 1.8, 0.0),
                               [(0.0, -2.0, 2.4, 0.0), (20.0, -12.0, 2.4, 0.0)])
    assert len(car.discs()[1]) > 3
    ref = straight_reverse(P, duration=12.0)
    field = ObstacleIndex.build(World.build((-30, -8, 8, 8), [], 0.1))
    ctrl = NmpcTracker(ref, P, cfg, field, moving=(car,))
    ocp, lay = ctrl._ocp, ctrl._ocp.layout
    rows_of = ca.Function("g", [ocp.w, ocp.p], [ocp.g])
    ctrl._backend = recorder
    for t in (0.0, 0.1, 0.2):
        ctrl.step(t, ref.state_at(t) + np.array([0.0, 0.15, 0.0, 0.0]))  # pushed towards the car
        w0, p = recorder.calls[-1]
        without = w0.copy()
        without[lay.s] = 0.0
        g = np.asarray(rows_of(without, p)).ravel()[lay.g_path[:, 1:]]
        assert g.min() < 0.0  # the car is within the clearance somewhere over the horizon
        np.testing.assert_allclose(w0[lay.s], np.maximum(-g, 0.0), rtol=0, atol=1e-9)
        all_discs = ctrl._prediction.discs(t, t + cfg.dt * np.arange(1, cfg.horizon + 1))
        states = w0[lay.z[1:, :4]]
        want, _ = nearest_discs(gaps_to_moving(states, all_discs, P), all_discs)
        np.testing.assert_allclose(p[ocp.params["moving"].slice], want.ravel(), rtol=0, atol=1e-12)
