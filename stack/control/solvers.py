"""Solver backends for a :class:`TrackingOcp`: IPOPT, and a Gauss-Newton SQP that can stop after one iteration (RTI).

Each backend is built once and then only called; ``solve`` takes a primal-dual guess and the parameters and
returns a :class:`SolveResult`, never raising on a failed or non-finite solve (the tracker decides what to do).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import casadi as ca
import numpy as np

from stack.control.ocp import TrackingOcp, structured_controls, structured_rows
from stack.core.config import ControllerConfig, IpoptConfig
from stack.optim.buffered import BufferedFunction, FreshBufferCall
from stack.optim.compiled import CodeCache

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
NLPSOL_INPUTS = ("x0", "p", "lbx", "ubx", "lbg", "ubg", "lam_x0", "lam_g0")
"""The inputs of a CasADi nlpsol in their order, as the buffered call passes them."""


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

    ``options.hessian`` 'exact' (default) uses the exact Hessian of the Lagrangian; 'gauss-newton' hands IPOPT
    ``J_r' J_r`` plus the clearance rows' curvature (:func:`gauss_newton_hessian`), cheaper per iteration
    on this least-squares problem. The IPOPT settings not in :class:`IpoptConfig` are fixed for a reason
    given beside each.
    """

    def __init__(self, ocp: TrackingOcp, max_iter: int, options: IpoptConfig = IpoptConfig(),
                 extra: dict | None = None, code: CodeCache | None = None) -> None:
        """``code`` None: interpreted; else IPOPT on the problem's generated code from that cache."""
        ipopt = {
            "print_level": 0, "sb": "yes", "max_iter": max_iter, "tol": options.tol,
            # Stop at the first iterate that is good enough for control (an iteration less in most steps);
            # the complementarity and feasibility parts are tightened from their loose defaults.
            "acceptable_tol": options.acceptable_tol, "acceptable_iter": options.acceptable_iter,
            "acceptable_constr_viol_tol": options.acceptable_constr_viol_tol,
            "acceptable_compl_inf_tol": options.acceptable_compl_inf_tol,
            # Every solve after the first starts next to the optimum, so start the barrier small and keep
            # the given multipliers instead of re-initialising them.
            "warm_start_init_point": "yes", "mu_init": options.mu_init, "mu_strategy": "adaptive",
            "warm_start_bound_push": 1e-6, "warm_start_mult_bound_push": 1e-6,
            # The problem is small and well scaled: skip the KKT residual check and MUMPS' scaling passes,
            # which showed up in profiles as a fixed cost per solve.
            "fast_step_computation": "yes", "linear_solver": "mumps",
            "mumps_permuting_scaling": 0, "mumps_scaling": 0,
        }
        ipopt.update(extra or {})
        opts = {"expand": True, "print_time": False, "error_on_fail": False, "calc_lam_p": False, "ipopt": ipopt}
        if options.hessian == "gauss-newton":
            opts["hess_lag"] = gauss_newton_hessian(ocp)
        if code is not None and options.hessian == "exact":
            # The generated code holds the exact Hessian; a user-given hess_lag is a Function of its own.
            self._solver = code.nlpsol("tracker", "ipopt", ocp.nlp(), opts)
        else:
            self._solver = ca.nlpsol("tracker", "ipopt", ocp.nlp(), opts)
        # Called through its zero-copy buffer: a plain call converted its eight argument vectors to CasADi
        # matrices and three results back on every solve, 17 % of a solve on parallel's closed loop (median
        # 3.35 -> 2.77 ms, interleaved, the same iterates to the last bit; measured).
        if tuple(self._solver.name_in()) != NLPSOL_INPUTS:
            raise RuntimeError(f"nlpsol inputs {self._solver.name_in()}: expected {NLPSOL_INPUTS}")
        self._call = BufferedFunction(self._solver)
        self._bounds = tuple(np.asarray(v, dtype=float).ravel() for v in (ocp.lbw, ocp.ubw, ocp.lbg, ocp.ubg))

    def solve(self, w0, lam_x0, lam_g0, p) -> SolveResult:
        """One IPOPT solve."""
        try:
            x, _, _, lam_x, lam_g, _ = self._call(w0, p, *self._bounds, lam_x0, lam_g0)
        except RuntimeError as exc:  # evaluation errors surface as exceptions in some CasADi paths
            return SolveResult(np.asarray(w0, dtype=float), np.asarray(lam_x0, dtype=float),
                               np.asarray(lam_g0, dtype=float), 0, f"exception: {exc}", False)
        stats = self._call.stats()
        status = str(stats.get("return_status", "unknown"))
        return SolveResult(x, lam_x, lam_g, int(stats.get("iter_count", 0)), status, status in IPOPT_SUCCESS)


class GaussNewtonSqpBackend:
    """Full-step SQP with the Gauss-Newton Hessian ``J_r' J_r`` and a sparse QP solver.

    With ``max_iter=1`` this is the real-time iteration: one QP per control period, linearised at the
    shifted previous solution. No line search: warm-started tracking problems sit inside the region where
    full Gauss-Newton steps contract, and a step budget is what makes the timing predictable.

    ``qpsol='hpipm'`` hands the QP to HPIPM's structure-exploiting interior point, which needs the
    stage-wise form: rows ordered [gap0 lincon0 gap1 lincon1 ...] with gaps as ``A x + B u - x+``, and the
    initial condition as equal bounds on the first state. The problem's own layout is already stage-wise
    (``z_k``, then the slacks and inputs of stage k as HPIPM's "controls"; stage N's slacks and clearance rows
    are stage N - 1's, because CasADi's HPIPM interface takes no controls at the last stage), so only the rows
    are permuted (:func:`stack.control.ocp.structured_rows`). ``'qrqp'`` (active set) is as fast in free space
    but measured failing or taking >100 ms per QP when many clearance rows turn active at once (the IPOPT rescue
    catches the failures). qrqp is the default: on the shipped scenarios it took 0.8-1.0 ms per real-time
    iteration where HPIPM took 2.0-2.3 ms (7 interior-point iterations; bench/nmpc.py compares them).

    The QP data and (qrqp) the QP are evaluated through buffers of their own, numpy nonzeros in and out, so a
    backend is not re-entrant: one solve at a time.
    """

    def __init__(self, ocp: TrackingOcp, max_iter: int, qpsol: str | None = None, step_tol: float = 1e-4,
                 qp_options: dict | None = None, code: CodeCache | None = None) -> None:
        """``code`` None: the QP data evaluated interpreted; else on its generated code from that cache."""
        w, p = ocp.w, ocp.p
        lay = ocp.layout
        n = lay.u.shape[0]
        qpsol = qpsol or "qrqp"
        self._structured = qpsol == "hpipm"
        if self._structured:
            self._rows, stage_rows = structured_rows(lay)
            self._signs = np.where(np.isin(self._rows, lay.g_dyn), -1.0, 1.0)
        else:
            self._rows, self._signs = np.arange(lay.n_g), np.ones(lay.n_g)
        self._init = lay.g_dyn[0]
        self._z0 = lay.z[0]
        jr = ca.jacobian(ocp.residuals, w)
        hess = ca.mtimes(jr.T, jr)
        # Dense gradient and rows: the buffered calls below hand nonzeros around, and these two are used as
        # plain vectors (the QP's linear term, the bounds).
        grad = ca.densify(ca.mtimes(jr.T, ocp.residuals) + ca.DM(ocp.linear_cost))
        jg = ca.jacobian(ocp.g, w)[self._rows.tolist(), :]
        jg = ca.mtimes(ca.diag(ca.DM(self._signs)), jg)
        qp_data = ca.Function("qp_data", [w, p], [hess, grad, jg, ca.densify(ocp.g)])
        # Called through buffers (numpy nonzeros in and out): converting the sparse matrices to DM and back
        # cost ten times the generated code itself (measured). The QP data's matrices come out with exactly
        # the sparsity the QP solver was built on, so their nonzeros go in as they are.
        self._qp_data = BufferedFunction(qp_data if code is None else code.function("tracker_qp_data", qp_data),
                                         nonzeros=True)
        opts: dict = {"error_on_fail": False}
        if qpsol == "qrqp":
            opts.update({"print_iter": False, "print_header": False, "print_info": False})
        elif qpsol == "osqp":
            opts.update({"osqp": {"verbose": False, "eps_abs": 1e-7, "eps_rel": 1e-7, "polish": True},
                         "warm_start_primal": True, "warm_start_dual": True})
        elif qpsol == "hpipm":
            opts.update({"N": n, "nx": [lay.z.shape[1]] * (n + 1), "nu": structured_controls(lay), "ng": stage_rows,
                         "hpipm": {"iter_max": 50, "res_g_max": 1e-8, "res_b_max": 1e-8, "res_d_max": 1e-8,
                                   "res_m_max": 1e-8, "warm_start": 0, "mode": "balance"}})
        opts.update(qp_options or {})
        qp = ca.conic("tracker_qp", qpsol, {"h": hess.sparsity(), "a": jg.sparsity()}, opts)
        # qrqp through a buffer (measured equal to plain calls, step after step); HPIPM gives wrong steps from
        # the second evaluation through one buffer on (CasADi 3.8, measured), so the others get a fresh buffer per call.
        self._qp = BufferedFunction(qp, nonzeros=True) if qpsol == "qrqp" else FreshBufferCall(qp)
        # The QP's inputs in call order, each with the zeros it gets when a step does not set it.
        self._qp_inputs = tuple((name, _frozen(np.zeros(qp.nnz_in(i)))) for i, name in enumerate(qp.name_in()))
        self._qp_out = {name: i for i, name in enumerate(qp.name_out())}
        # The row bounds in QP order and sign, so that a step's bounds are these minus the signed rows:
        # a row flipped by sign -1 has bounds (-ubg, -lbg).
        r, sg = self._rows, self._signs
        self._lba = np.where(sg > 0, ocp.lbg[r], -ocp.ubg[r])
        self._uba = np.where(sg > 0, ocp.ubg[r], -ocp.lbg[r])
        self._identity_rows = bool(np.array_equal(r, np.arange(lay.n_g)) and np.all(sg == 1.0))
        self._max_iter = max_iter
        self._step_tol = step_tol
        self._ocp = ocp

    def _bounds(self, w: np.ndarray, g: np.ndarray) -> dict:
        """QP bounds on the step: rows in QP order and sign, the initial condition as fixed bounds if structured."""
        gq = g if self._identity_rows else g[self._rows] * self._signs
        lbx, ubx = self._ocp.lbw - w, self._ocp.ubw - w
        if self._structured:
            lbx[self._z0] = ubx[self._z0] = -g[self._init]
        return {"lba": self._lba - gq, "uba": self._uba - gq, "lbx": lbx, "ubx": ubx}

    def solve(self, w0, lam_x0, lam_g0, p) -> SolveResult:
        """Up to ``max_iter`` Gauss-Newton steps from ``w0``."""
        w = np.asarray(w0, dtype=float).copy()
        lam_x, lam_g = np.asarray(lam_x0, dtype=float).copy(), np.asarray(lam_g0, dtype=float).copy()
        status, success, it = "not_run", False, 0
        out = self._qp_out
        for it in range(1, self._max_iter + 1):
            h, q, a, g = self._qp_data(w, p)
            if not (all_finite(g) and all_finite(q)):
                return SolveResult(w, lam_x, lam_g, it, "non-finite linearisation", False)
            given = {"h": h, "g": q, "a": a, "lam_x0": lam_x, **self._bounds(w, g),
                     "lam_a0": lam_g if self._identity_rows else lam_g[self._rows] * self._signs}
            try:
                sol = self._qp(*(given.get(name, zeros) for name, zeros in self._qp_inputs))
            except RuntimeError as exc:  # CasADi's argument checks raise instead of reporting
                return SolveResult(w, lam_x, lam_g, it, f"exception: {exc}", False)
            stats = self._qp.stats()
            status = str(stats.get("return_status", "unknown"))
            success = bool(stats.get("success", False))
            dw = sol[out["x"]]
            if not success or not all_finite(dw):
                return SolveResult(w, lam_x, lam_g, it, status, False)
            w = w + dw
            lam_x = sol[out["lam_x"]]
            if self._identity_rows:
                lam_g = sol[out["lam_a"]]
            else:
                lam_g = np.zeros_like(lam_g)
                lam_g[self._rows] = sol[out["lam_a"]] * self._signs
            if self._structured:
                # The initial condition was a bound here but is a row of the NLP: move its multiplier over.
                lam_g[self._init] = lam_x[self._z0]
                lam_x[self._z0] = 0.0
            if it < self._max_iter and np.max(np.abs(dw)) < self._step_tol:
                break
        return SolveResult(w, lam_x, lam_g, it, status, success)


def all_finite(a: np.ndarray) -> bool:
    """Whether every entry of ``a`` is finite (the method form: ``np.all``'s dispatch costs as much as the test on
    arrays of this size, measured)."""
    return bool(np.isfinite(a).all())


def _frozen(a: np.ndarray) -> np.ndarray:
    """``a`` made read-only."""
    a.setflags(write=False)
    return a


class RescuedBackend:
    """A fast backend whose failures are retried once by a robust one from the same guess.

    The active-set QP of the Gauss-Newton backends is fast in the common case but can fail when the soft
    clearance rows are active and cannot all be met (a disturbance pushing a body at an obstacle, measured);
    falling back to the shifted previous solution there is open loop exactly when feedback matters most.
    """

    def __init__(self, primary: Backend, rescue: Backend) -> None:
        self._primary = primary
        self._rescue = rescue

    def solve(self, w0, lam_x0, lam_g0, p) -> SolveResult:
        """The primary's result, or the rescue's when the primary failed (status says so)."""
        first = self._primary.solve(w0, lam_x0, lam_g0, p)
        if first.success and all_finite(first.w):
            return first
        second = self._rescue.solve(w0, lam_x0, lam_g0, p)
        return SolveResult(second.w, second.lam_x, second.lam_g, first.iterations + second.iterations,
                           f"rescued by ipopt ({first.status})" if second.success else second.status,
                           second.success)


def make_backend(cfg: ControllerConfig, ocp: TrackingOcp, code: CodeCache | None = None) -> Backend:
    """The backend for ``cfg.solver``.

    'ipopt': IPOPT. 'sqp': Gauss-Newton SQP to convergence (at most ``cfg.max_iter`` QPs). 'rti': the real-time
    iteration, one QP per step. Both Gauss-Newton variants hand a failed QP to IPOPT (:class:`RescuedBackend`).
    With ``cfg.compiled`` the backend runs on generated code from ``code`` (default the user's cache); the
    rescue of the Gauss-Newton variants stays interpreted (it is rare, and its compile is the long one).
    """
    code = (code or CodeCache.default()) if cfg.compiled else None
    ipopt = IpoptBackend(ocp, cfg.max_iter, cfg.ipopt, code=code if cfg.solver == "ipopt" else None)
    if cfg.solver == "ipopt":
        return ipopt
    if cfg.solver == "sqp":
        return RescuedBackend(GaussNewtonSqpBackend(ocp, cfg.max_iter, cfg.qp_solver, code=code), ipopt)
    if cfg.solver == "rti":
        return RescuedBackend(GaussNewtonSqpBackend(ocp, 1, cfg.qp_solver, code=code), ipopt)
    raise ValueError(f"unknown solver {cfg.solver!r}; expected one of {SOLVERS}")
