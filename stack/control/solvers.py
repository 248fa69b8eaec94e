"""Solver backends for a :class:`TrackingOcp`: IPOPT, and a Gauss-Newton SQP that can stop after one iteration (RTI).

Each backend is built once and then only called; ``solve`` takes a primal-dual guess and the parameters and
returns a :class:`SolveResult`, never raising on a failed or non-finite solve (the tracker decides what to do).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import casadi as ca
import numpy as np

from stack.control.ocp import TrackingOcp

SOLVERS = ("ipopt", "sqp", "rti")
"""Backend names accepted by :func:`make_backend` (the values of ``ControllerConfig.solver``)."""


@dataclass(frozen=True, slots=True)
class SolveResult:
    """What one solve produced."""

    w: np.ndarray
    """Primal solution (or the last iterate)."""
    lam_x: np.ndarray
    """Multipliers of the variable bounds."""
    lam_g: np.ndarray
    """Multipliers of the constraints."""
    iterations: int
    """Iterations taken (IPOPT iterations or SQP steps)."""
    status: str
    """The backend's status text."""
    success: bool
    """True when the backend reports convergence (RTI: the QP solved)."""


class Backend(Protocol):
    """A solver for one fixed :class:`TrackingOcp`."""

    def solve(self, w0: np.ndarray, lam_x0: np.ndarray, lam_g0: np.ndarray, p: np.ndarray) -> SolveResult:
        """Solve from the given guess with parameters ``p``."""
        ...


IPOPT_SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def gauss_newton_hessian(ocp: TrackingOcp):
    """``hess_lag`` for nlpsol: ``lam_f J_r' J_r`` plus the exact curvature of the clearance rows (upper triangle).

    The dynamics' curvature is left out (small multipliers times mild nonlinearity); the clearance rows' is
    kept because their multipliers reach ``w_clearance`` when active, and without it IPOPT zigzagged to its
    iteration cap along a wall (measured).
    """
    lam_f = ca.SX.sym("lam_f")
    lam_g = ca.SX.sym("lam_g", ocp.g.shape[0])
    jr = ca.jacobian(ocp.residuals, ocp.w)
    h = lam_f * ca.mtimes(jr.T, jr)
    rows = np.asarray(ocp.layout.g_path[:, 1:]).ravel()
    if rows.size:
        h = h + ca.hessian(ca.dot(lam_g[rows.tolist()], ocp.g[rows.tolist()]), ocp.w)[0]
    h = ca.triu(h)
    return ca.Function("nlp_hess_l", [ocp.w, ocp.p, lam_f, lam_g], [h], ["x", "p", "lam_f", "lam_g"],
                       ["triu_hess_gamma_x_x"])


class IpoptBackend:
    """IPOPT with MUMPS, primal-dual warm started (``warm_start_init_point``, small ``mu_init``).

    ``hessian='gauss-newton'`` (default) hands IPOPT ``J_r' J_r`` instead of the exact Hessian of the
    Lagrangian: the cost is least squares and the tracking residuals are small, so the iterations barely
    change while each Hessian evaluation is about ten times cheaper (measured: one more iteration in four
    solves out of ten, ~1 ms less per solve).
    """

    def __init__(self, ocp: TrackingOcp, max_iter: int, tol: float = 1e-6, hessian: str = "exact",
                 extra: dict | None = None) -> None:
        if hessian not in ("gauss-newton", "exact"):
            raise ValueError(f"unknown hessian {hessian!r}")
        ipopt = {
            "print_level": 0, "sb": "yes", "max_iter": max_iter, "tol": tol,
            # Stop at the first iterate that is good enough for control (an iteration less in most steps);
            # the complementarity and feasibility parts are tightened from their loose defaults.
            "acceptable_tol": 1e-4, "acceptable_iter": 1, "acceptable_constr_viol_tol": 1e-5,
            "acceptable_compl_inf_tol": 1e-4,
            # Every solve after the first starts next to the optimum, so start the barrier small and keep
            # the given multipliers instead of re-initialising them.
            "warm_start_init_point": "yes", "mu_init": 1e-3, "mu_strategy": "adaptive",
            "warm_start_bound_push": 1e-6, "warm_start_mult_bound_push": 1e-6,
            # The problem is small and well scaled: skip the KKT residual check and MUMPS' scaling passes,
            # which showed up in profiles as a fixed cost per solve.
            "fast_step_computation": "yes", "linear_solver": "mumps",
            "mumps_permuting_scaling": 0, "mumps_scaling": 0,
        }
        ipopt.update(extra or {})
        opts = {"expand": True, "print_time": False, "error_on_fail": False, "calc_lam_p": False, "ipopt": ipopt}
        if hessian == "gauss-newton":
            opts["hess_lag"] = gauss_newton_hessian(ocp)
        self._solver = ca.nlpsol("tracker", "ipopt", ocp.nlp(), opts)
        self._bounds = {"lbx": ocp.lbw, "ubx": ocp.ubw, "lbg": ocp.lbg, "ubg": ocp.ubg}

    def solve(self, w0, lam_x0, lam_g0, p) -> SolveResult:
        """One IPOPT solve."""
        try:
            sol = self._solver(x0=w0, lam_x0=lam_x0, lam_g0=lam_g0, p=p, **self._bounds)
        except RuntimeError as exc:  # evaluation errors surface as exceptions in some CasADi paths
            return SolveResult(np.asarray(w0, dtype=float), np.asarray(lam_x0, dtype=float),
                               np.asarray(lam_g0, dtype=float), 0, f"exception: {exc}", False)
        stats = self._solver.stats()
        status = str(stats.get("return_status", "unknown"))
        return SolveResult(np.asarray(sol["x"]).ravel(), np.asarray(sol["lam_x"]).ravel(),
                           np.asarray(sol["lam_g"]).ravel(), int(stats.get("iter_count", 0)), status,
                           status in IPOPT_SUCCESS)


class GaussNewtonSqpBackend:
    """Full-step SQP with the Gauss-Newton Hessian ``J_r' J_r`` and a sparse QP solver.

    With ``max_iter=1`` this is the real-time iteration: one QP per control period, linearised at the
    shifted previous solution. No line search: warm-started tracking problems sit inside the region where
    full Gauss-Newton steps contract, and a step budget is what makes the timing predictable.
    """

    def __init__(self, ocp: TrackingOcp, max_iter: int, qpsol: str = "qrqp", step_tol: float = 1e-4,
                 qp_options: dict | None = None) -> None:
        w, p = ocp.w, ocp.p
        jr = ca.jacobian(ocp.residuals, w)
        hess = ca.mtimes(jr.T, jr)
        grad = ca.mtimes(jr.T, ocp.residuals) + ca.DM(ocp.linear_cost)
        jg = ca.jacobian(ocp.g, w)
        self._qp_data = ca.Function("qp_data", [w, p], [hess, grad, jg, ocp.g])
        opts = {"error_on_fail": False}
        if qpsol == "qrqp":
            opts.update({"print_iter": False, "print_header": False, "print_info": False})
        elif qpsol == "osqp":
            opts.update({"osqp": {"verbose": False, "eps_abs": 1e-7, "eps_rel": 1e-7, "polish": True},
                         "warm_start_primal": True, "warm_start_dual": True})
        opts.update(qp_options or {})
        self._qp = ca.conic("tracker_qp", qpsol, {"h": hess.sparsity(), "a": jg.sparsity()}, opts)
        self._max_iter = max_iter
        self._step_tol = step_tol
        self._ocp = ocp

    def solve(self, w0, lam_x0, lam_g0, p) -> SolveResult:
        """Up to ``max_iter`` Gauss-Newton steps from ``w0``."""
        o = self._ocp
        w = np.asarray(w0, dtype=float).copy()
        lam_x, lam_g = np.asarray(lam_x0, dtype=float), np.asarray(lam_g0, dtype=float)
        status, success, it = "not_run", False, 0
        for it in range(1, self._max_iter + 1):
            h, q, a, g = self._qp_data(w, p)
            g = np.asarray(g).ravel()
            if not (np.all(np.isfinite(g)) and np.all(np.isfinite(np.asarray(q)))):
                return SolveResult(w, lam_x, lam_g, it, "non-finite linearisation", False)
            try:
                sol = self._qp(h=h, g=q, a=a, lba=o.lbg - g, uba=o.ubg - g, lbx=o.lbw - w, ubx=o.ubw - w,
                               x0=np.zeros_like(w), lam_x0=lam_x, lam_a0=lam_g)
            except RuntimeError as exc:  # CasADi's argument checks raise instead of reporting
                return SolveResult(w, lam_x, lam_g, it, f"exception: {exc}", False)
            stats = self._qp.stats()
            status = str(stats.get("return_status", "unknown"))
            success = bool(stats.get("success", False))
            dw = np.asarray(sol["x"]).ravel()
            if not success or not np.all(np.isfinite(dw)):
                return SolveResult(w, lam_x, lam_g, it, status, False)
            w = w + dw
            lam_x, lam_g = np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_a"]).ravel()
            if np.max(np.abs(dw)) < self._step_tol:
                break
        return SolveResult(w, lam_x, lam_g, it, status, success)


def make_backend(name: str, ocp: TrackingOcp, max_iter: int) -> Backend:
    """The backend for ``ControllerConfig.solver``: 'ipopt', 'sqp' (GN-SQP to convergence) or 'rti' (one step)."""
    if name == "ipopt":
        return IpoptBackend(ocp, max_iter)
    if name == "sqp":
        return GaussNewtonSqpBackend(ocp, max_iter)
    if name == "rti":
        return GaussNewtonSqpBackend(ocp, 1)
    raise ValueError(f"unknown solver {name!r}; expected one of {SOLVERS}")
