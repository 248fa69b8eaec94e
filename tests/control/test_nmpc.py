"""Closed-loop behaviour of the NMPC tracker on scenario-free references (bounds measured, margins stated)."""

import dataclasses
import math
import shutil

import numpy as np
import pytest

from stack.control import NmpcTracker
from stack.control.demo import reverse_s_curve, straight_reverse
from stack.core.config import ControllerConfig, ObserverConfig
from stack.core.geometry import box_polygon
from stack.core.obstacle_index import ObstacleIndex
from stack.core.vehicle import VehicleParams
from stack.core.world import FootprintChecker, World
from stack.optim.blocks import rig_values

P = VehicleParams()
BIAS = math.radians(2.0)


@pytest.fixture(scope="module")
def straight():
    return straight_reverse(P, duration=10.0)


@pytest.fixture(scope="module")
def s_curve():
    return reverse_s_curve(P, duration=15.0)


@pytest.mark.parametrize("solver", ["ipopt", "sqp", "rti"])
def test_lateral_offset_on_a_straight_reverse_dies_out(straight, solver, run_loop, Disturbance):
    ctrl = NmpcTracker(straight, P, ControllerConfig(solver=solver))
    run = run_loop(ctrl, straight, P, Disturbance(offset=0.3, yaw_offset=math.radians(3.0)), duration=8.0)
    e = np.abs(run.e_ct)
    assert e[0] == pytest.approx(0.3, abs=1e-6)
    # Measured (all three solvers): 0.021 m at 4 s and 0.0063 m over 6-8 s; bounds leave ~3x margin.
    assert e[40] < 0.06
    assert e[60:].max() < 0.02
    assert not run.failed.any()
    assert e.max() < 0.45, "the adverse heading may grow the error at first (measured 0.33 m), not run away"


def test_a_steering_bias_without_estimation_stays_bounded(s_curve, run_loop, Disturbance):
    ctrl = NmpcTracker(s_curve, P, ControllerConfig(solver="rti", estimate_bias=False))
    run = run_loop(ctrl, s_curve, P, Disturbance(steer_bias=BIAS, speed_scale=0.05), duration=12.0, seed=1)
    # Measured 0.03 m worst case after the first seconds; 0.08 m leaves a margin of more than 2x.
    assert np.abs(run.e_ct[30:]).max() < 0.08
    assert np.all(run.bias == 0.0)


def test_bias_estimate_converges_and_removes_the_offset(s_curve, run_loop, Disturbance):
    d = Disturbance(steer_bias=BIAS, speed_scale=0.05, position_noise=0.01, yaw_noise=math.radians(0.2))
    runs = {}
    for estimate in (False, True):
        ctrl = NmpcTracker(s_curve, P, ControllerConfig(solver="rti", estimate_bias=estimate))
        runs[estimate] = run_loop(ctrl, s_curve, P, d, duration=15.0, seed=3)
    est = runs[True].bias
    # Measured: mean 1.99 deg over the last 5 s for a 2 deg bias; 0.3 deg tolerance is ~5 noise stds.
    assert abs(np.degrees(est[100:].mean()) - 2.0) < 0.3
    assert abs(np.degrees(est[-1]) - 2.0) < 0.5
    rms = {k: float(np.sqrt(np.mean(r.e_ct[40:] ** 2))) for k, r in runs.items()}
    # Measured 0.008 m with the estimate against 0.018 m without.
    assert rms[True] < 0.7 * rms[False]


def test_iteration_cap_failures_fall_back_to_finite_commands(straight, run_loop, Disturbance):
    ctrl = NmpcTracker(straight, P, ControllerConfig(solver="ipopt", max_iter=1, max_consecutive_failures=1000))
    run = run_loop(ctrl, straight, P, Disturbance(offset=0.2), duration=2.0)
    assert run.failed.all() and ctrl.failures == len(run.failed)
    assert np.all(np.isfinite(run.u))
    # The fallback is the shifted plan, so the rig keeps reversing at the planned speed.
    np.testing.assert_allclose(run.u[:, 0], -1.0, atol=1e-9)


def test_a_nan_measurement_is_a_counted_failure_and_the_loop_carries_on(s_curve):
    ctrl = NmpcTracker(s_curve, P, ControllerConfig(solver="ipopt"))
    x0 = s_curve.x[0]
    outs = [ctrl.step(0.0, x0), ctrl.step(0.1, s_curve.state_at(0.1))]
    bad = ctrl.step(0.2, np.array([np.nan, x0[1], x0[2], x0[3]]))
    assert bad.diagnostics.failed and bad.diagnostics.status == "invalid_measurement"
    assert np.all(np.isfinite(bad.u)) and np.all(np.isfinite(bad.diagnostics.predicted))
    # The fallback is the last good solution shifted by one period (its tail extended by the model).
    np.testing.assert_allclose(bad.diagnostics.predicted[:-1], outs[1].diagnostics.predicted[1:], atol=1e-12)
    assert bad.u[0] == pytest.approx(-1.0, abs=0.2)
    good = ctrl.step(0.3, s_curve.state_at(0.3))
    assert not good.diagnostics.failed and good.diagnostics.status == "ok"
    assert ctrl.failures == 1
    n = ctrl._cfg.horizon
    assert good.diagnostics.predicted.shape == (n + 1, 4) and good.diagnostics.reference.shape == (n + 1, 4)


def test_clearance_constraints_halve_how_far_an_unmodelled_slip_pushes_the_trailer_into_a_wall(
        straight, run_loop, Disturbance):
    # A wall only the trailer passes (x in [-15, -8]), its face 0.15 m beside the planned trailer side; a
    # constant 0.03 rad/s trailer yaw-rate disturbance (lateral slip) that the model does not know drifts the
    # trailer towards it (the observer is off: it would learn part of the drift as a bias).
    world = World.build((-20, -6, 8, 6), [box_polygon(-11.5, -2.15, 7.0, 2.0, 0.0)], 0.1)
    checker = FootprintChecker.build(world, P)
    assert checker.clearance(straight.x).min() == pytest.approx(0.15, abs=1e-9)
    clearance = {}
    for name, obstacles in (("none", None), ("exact", ObstacleIndex.build(world))):
        ctrl = NmpcTracker(straight, P, ControllerConfig(solver="ipopt", estimate_bias=False), obstacles)
        run = run_loop(ctrl, straight, P, Disturbance(trailer_yaw_rate=0.03), duration=10.0)
        assert not run.failed.any()
        clearance[name] = float(checker.clearance(run.x).min())
    # Measured: -0.261 m without the clearance rows (-0.133 m with the disc covers' rows of before). The rows cut
    # the penetration but cannot prevent it: each solve believes the drift has stopped.
    assert clearance["none"] < -0.2, clearance
    assert clearance["exact"] > clearance["none"] + 0.08, clearance


def test_after_max_consecutive_failures_the_tracker_stops_the_rig_and_says_it_gave_up(straight):
    ctrl = NmpcTracker(straight, P, ControllerConfig(solver="ipopt", max_iter=1, max_consecutive_failures=3))
    outs = [ctrl.step(0.1 * k, straight.state_at(0.1 * k) + np.array([0.0, 0.2, 0.0, 0.0])) for k in range(4)]
    assert all(o.diagnostics.failed for o in outs)
    assert [o.diagnostics.abort for o in outs] == [False, False, True, True]
    assert outs[2].u[0] == 0.0 and "gave up" in outs[2].diagnostics.status
    assert outs[1].u[0] != 0.0, "before giving up it drives the shifted previous solution"


def test_a_good_solve_resets_the_failure_count(s_curve):
    ctrl = NmpcTracker(s_curve, P, ControllerConfig(solver="ipopt", max_consecutive_failures=2))
    x0 = s_curve.x[0]
    ctrl.step(0.0, x0)
    assert ctrl.step(0.1, np.full(4, np.nan)).diagnostics.failed
    assert not ctrl.step(0.2, s_curve.state_at(0.2)).diagnostics.failed
    out = ctrl.step(0.3, np.full(4, np.nan))
    assert out.diagnostics.failed and not out.diagnostics.abort


def test_ipopt_with_the_gauss_newton_hessian_reaches_the_same_commands(s_curve):
    from stack.core.config import IpoptConfig

    exact = NmpcTracker(s_curve, P, ControllerConfig(solver="ipopt"))
    gauss = NmpcTracker(s_curve, P, ControllerConfig(solver="ipopt", ipopt=IpoptConfig(hessian="gauss-newton")))
    offset = np.array([0.0, 0.15, 0.0, 0.0])
    for k in range(5):
        a, b = (c.step(0.1 * k, s_curve.state_at(0.1 * k) + offset) for c in (exact, gauss))
        assert not a.diagnostics.failed and not b.diagnostics.failed
        # Both converge to the same optimum (to IPOPT's acceptable tolerance): commands agree to a few mrad.
        np.testing.assert_allclose(a.u, b.u, atol=5e-3)


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler on this machine")
@pytest.mark.parametrize("solver", ["ipopt", "rti"])
def test_the_compiled_tracker_gives_the_interpreted_commands(s_curve, solver, tmp_path):
    from stack.optim.compiled import CodeCache

    # A short horizon keeps the compile of the test's own problem to seconds (the default horizon's takes ~30 s).
    cfg = ControllerConfig(solver=solver, horizon=6)
    plain = NmpcTracker(s_curve, P, dataclasses.replace(cfg, compiled=False))
    compiled = NmpcTracker(s_curve, P, dataclasses.replace(cfg, compiled=True), code=CodeCache(tmp_path))
    assert list(tmp_path.glob("*.so")), "a C compiler is on this machine, so the tracker must have been compiled"
    offset = np.array([0.0, 0.15, 0.0, 0.0])
    for k in range(5):
        a, b = (c.step(0.1 * k, s_curve.state_at(0.1 * k) + offset) for c in (plain, compiled))
        assert not a.diagnostics.failed and not b.diagnostics.failed
        np.testing.assert_allclose(b.u, a.u, atol=1e-8)


@pytest.fixture(scope="module")
def walled():
    """A straight reverse between two walls, the trailer's side 0.15 m from one: the map's obstacles."""
    walls = [box_polygon(-11.5, -2.15, 7.0, 2.0, 0.0), box_polygon(-4.0, 2.6, 6.0, 1.0, 0.2)]
    return ObstacleIndex.build(World.build((-20, -6, 8, 6), walls, 0.1))


def test_the_parameters_clearance_terms_and_slacks_are_those_of_the_exact_terms_and_of_g(straight, walled,
                                                                                          recorder):
    import casadi as ca

    from stack.optim.exact_clearance import ExactTerms, TermCounts

    cfg = ControllerConfig(solver="rti", horizon=12, compiled=False, estimate_bias=True,
                           observer=ObserverConfig(estimate_geometry=False))
    ctrl = NmpcTracker(straight, P, cfg, walled)
    terms = ExactTerms(walled, P, TermCounts(points=cfg.clearance_points), cfg.clearance_sharpness)
    ocp, lay = ctrl._ocp, ctrl._ocp.layout
    rows_of = ca.Function("g", [ocp.w, ocp.p], [ocp.g])
    ctrl._backend = recorder
    rng = np.random.default_rng(11)
    for i in range(6):
        t = 8.0 + 0.1 * i
        y = straight.state_at(t) + np.array([0.0, -0.1 * i, 0.02, -0.03])  # pushed towards the trailer's wall
        ctrl.step(t, y)
        w0, p = recorder.calls[-1]
        x_ref = p[ocp.params["x_ref"].slice].reshape(-1, 4)
        u_ref = p[ocp.params["u_ref"].slice].reshape(-1, 2)
        here = terms.at(w0[lay.z[1:, :4]])
        plan = terms.at(np.round(x_ref[1:], 9)).rows  # the plan's own rows, at its states to the nanometre
        relax = np.maximum(cfg.clearance_tolerance - (plan - cfg.clearance_margin), 0.0)
        rows = here.rows - cfg.clearance_margin + relax
        want_p = ocp.params.pack(x0=y, steer0=p[ocp.params["steer0"].slice][0], bias=ctrl.bias_estimate,
                                 gain=ctrl.speed_gain_estimate, x_ref=x_ref, u_ref=u_ref, corners=here.corners,
                                 points=here.points, shift=here.least, relax=relax, rig=rig_values(P), dt=cfg.dt,
                                 lengths=[ctrl.rig.hitch_offset, ctrl.rig.trailer_wheelbase],
                                 plan_lengths=straight.lengths)
        np.testing.assert_allclose(p, want_p, rtol=0, atol=1e-11)
        np.testing.assert_allclose(w0[lay.z[0, :4]], y, rtol=0, atol=1e-12)
        # The slacks lifted from the terms are those a full evaluation of the rows asks for.
        without = w0.copy()
        without[lay.s] = 0.0
        g = np.asarray(rows_of(without, p)).ravel()
        np.testing.assert_allclose(g[lay.g_path[:, 1:]], rows, rtol=0, atol=1e-9)
        np.testing.assert_allclose(w0[lay.s], np.maximum(-g[lay.g_path[:, 1:]], 0.0), rtol=0, atol=1e-9)
        assert (w0[lay.s] > 0).any() or i < 2  # the pushes reach the walls
        # The next guess: a perturbed "solution" whose later stages drift further towards the wall.
        ctrl._w = w0 + rng.normal(0, 0.01, w0.shape)
        ctrl._w[lay.z[:, 1]] -= np.linspace(0.0, 0.1, lay.z.shape[0])
