"""The backends (stack.control.solvers), called through buffers: the Gauss-Newton ones take the steps of a plain
CasADi formulation of the same QP, IPOPT gives what a plain call of its solver gives."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from stack.control.ocp import build_tracking_ocp
from stack.control.solvers import GaussNewtonSqpBackend, IpoptBackend
from stack.core.config import ControllerConfig
from stack.optim.blocks import rig_values
from stack.optim.exact_clearance import TermCounts
from stack.core.vehicle import VehicleParams

P = VehicleParams()
QUIET = {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False}


def _guess(ocp, rng):
    """A feasible-ish guess, parameters and multipliers: a slow reverse, with the clearance models of a wall."""
    lay, params = ocp.layout, ocp.params
    n = lay.u.shape[0]
    x_ref = np.column_stack((-0.5 * 0.1 * np.arange(n + 1), np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1)))
    w = np.zeros(lay.n_w)
    w[lay.z[:, :4]] = x_ref + rng.normal(0, 0.05, x_ref.shape)
    w[lay.z[:, 4]] = rng.normal(0, 0.05, n + 1)
    w[lay.u] = np.column_stack((np.full(n, -0.5), rng.normal(0, 0.05, n)))
    values = {"x0": x_ref[0] + [0.0, 0.1, 0.02, 0.0], "steer0": 0.0, "bias": 0.01, "gain": 1.0, "x_ref": x_ref,
              "u_ref": np.column_stack((np.full(n, -0.5), np.zeros(n))), "corners": 0.0, "points": 0.0,
              "shift": 0.0, "relax": 0.0, "rig": rig_values(P), "dt": 0.1, "lengths": [1.159, 2.693], "plan_lengths": [1.159, 2.693]}
    if ocp.counts is not None:
        # A wall along y = -1.3 (gradient +y): every corner's model; the vertices a row of posts along y = -1.6.
        corners = np.zeros((n, ocp.counts.corner_slots, 3))
        corners[..., 1], corners[..., 2] = 1.0, 1.3
        points = np.zeros((n, ocp.counts.point_slots, 2))
        points[..., 0], points[..., 1] = np.linspace(-5.0, 1.0, ocp.counts.point_slots), -1.6
        values.update(corners=corners, points=points, shift=0.1, relax=0.0)
        w[lay.s] = 0.05
    return w, params.pack(**values), np.zeros(lay.n_w), rng.normal(0, 0.1, lay.n_g)


def _reference_rti_step(ocp, w, p):
    """One Gauss-Newton QP step in the unstructured form, solved to a tight tolerance by IPOPT (a reference that
    shares no code with the backends' QP solvers; qrqp, warm-started with these guesses' random multipliers, was
    seen to return steps that leave the slacks' bounds)."""
    jr = ca.jacobian(ocp.residuals, ocp.w)
    hess = ca.mtimes(jr.T, jr)
    grad = ca.mtimes(jr.T, ocp.residuals) + ca.DM(ocp.linear_cost)
    jg = ca.jacobian(ocp.g, ocp.w)
    h, q, a, g = ca.Function("data", [ocp.w, ocp.p], [hess, grad, jg, ocp.g])(w, p)
    g = np.asarray(g).ravel()
    qp = ca.conic("reference", "nlpsol", {"h": hess.sparsity(), "a": jg.sparsity()},
                  {"nlpsol": "ipopt", "nlpsol_options": {"ipopt.print_level": 0, "print_time": False,
                                                          "ipopt.tol": 1e-12}})
    sol = qp(h=h, g=q, a=a, lba=ocp.lbg - g, uba=ocp.ubg - g, lbx=ocp.lbw - w, ubx=ocp.ubw - w)
    assert qp.stats()["success"]
    return w + np.asarray(sol["x"]).ravel()


@pytest.mark.parametrize("qpsol", ["hpipm", "qrqp"])
@pytest.mark.parametrize("clearance", [True, False])
def test_a_real_time_iteration_takes_the_step_of_the_unstructured_qp(clearance, qpsol):
    """HPIPM on the stage-wise rows (the last stage's clearance rows and slacks moved to stage N - 1), and qrqp
    through its buffers, solve the QP of the problem as declared."""
    cfg = ControllerConfig(horizon=8)
    ocp = build_tracking_ocp(P, cfg, TermCounts(points=cfg.clearance_points) if clearance else None)
    backend = GaussNewtonSqpBackend(ocp, 1, qpsol)
    rng = np.random.default_rng(2)
    for _ in range(3):
        w, p, lam_x, lam_g = _guess(ocp, rng)
        if qpsol == "qrqp":  # an active set warm-started from random multipliers is not a fair test of it
            lam_g = np.zeros_like(lam_g)
        got = backend.solve(w, lam_x, lam_g, p)
        assert got.success and got.iterations == 1
        want = _reference_rti_step(ocp, w, p)
        np.testing.assert_allclose(got.w, want, rtol=0, atol=1e-6)
        assert np.all(got.w >= ocp.lbw - 1e-9) and np.all(got.w <= ocp.ubw + 1e-9)


def test_a_non_finite_guess_and_ill_posed_bounds_are_failures_not_exceptions():
    cfg = ControllerConfig(horizon=6)
    ocp = build_tracking_ocp(P, cfg, TermCounts(points=cfg.clearance_points))
    backend = GaussNewtonSqpBackend(ocp, 1)
    w, p, lam_x, lam_g = _guess(ocp, np.random.default_rng(0))
    bad = w.copy()
    bad[ocp.layout.z[3, 0]] = np.nan
    res = backend.solve(bad, lam_x, lam_g, p)
    assert not res.success and res.status == "non-finite linearisation"
    beyond = w.copy()
    beyond[ocp.layout.u[0, 0]] = 1e3  # outside its bounds: lbx - w > ubx - w cannot happen, so the QP just solves
    assert backend.solve(beyond, lam_x, lam_g, p).iterations == 1


def test_ipopt_through_its_buffer_gives_the_plain_calls_solutions_solve_after_solve():
    """One buffer, many solves, each warm-started from the last (as the tracker does): every iterate, multiplier,
    status and iteration count as a plain call of the same solver gives them (a buffer reused across calls was
    seen to go wrong with another of CasADi's solvers)."""
    cfg = ControllerConfig(horizon=8)
    ocp = build_tracking_ocp(P, cfg, TermCounts(points=cfg.clearance_points))
    backend = IpoptBackend(ocp, 30)
    rng = np.random.default_rng(4)
    w, p, lam_x, lam_g = _guess(ocp, rng)
    lam_g = np.zeros_like(lam_g)
    for k in range(6):
        got = backend.solve(w, lam_x, lam_g, p)
        plain = backend._solver(x0=w, p=p, lam_x0=lam_x, lam_g0=lam_g, lbx=ocp.lbw, ubx=ocp.ubw, lbg=ocp.lbg,
                                ubg=ocp.ubg)
        stats = backend._solver.stats()
        assert got.success and got.status == stats["return_status"] and got.iterations == stats["iter_count"]
        for mine, theirs in ((got.w, plain["x"]), (got.lam_x, plain["lam_x"]), (got.lam_g, plain["lam_g"])):
            np.testing.assert_array_equal(mine, np.asarray(theirs).ravel())
        # The next solve starts from this one, its reference moved on a little, as a tracker's does.
        w, lam_x, lam_g = got.w, got.lam_x, got.lam_g
        p = p + rng.normal(0, 1e-3, p.shape) * (np.abs(p) > 0)
