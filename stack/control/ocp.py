"""The tracking optimal-control problem, declared as blocks: parameters, stage variables, residuals and rows.

Multiple shooting over ``N`` stages of ``dt`` on the one rig model (:func:`stack.optim.blocks.stage_model`).
Stage state ``z = (x_r, y_r, psi1, psi2, steer)``: ``steer`` is the actuator angle at the stage's start, which
is the command sent for the period before (the plant ramps the actuator to its command within a period).
Stage input ``u = (v_r, steer_rate)``: the command for stage k is ``steer_k + dt * steer_rate_k``, and the
actuator ramps to it over the stage, exactly as the plant applies it; the rate bound is the actuator's.

The cost is ``0.5 |r(w, p)|^2 + c' w``: least-squares residuals (so SQP/RTI can use a Gauss-Newton Hessian)
plus the L1 price of the clearance slacks. Nothing here knows about a particular solver.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from stack.core.config import ControllerConfig
from stack.core.footprint import body_point_gaps, hitch_limit
from stack.core.kinematics import casadi_math, trailer_axle_xy
from stack.core.vehicle import VehicleParams
from stack.optim.blocks import RIG_SIZE, rig_from, rig_symbol, stage_model, with_lengths
from stack.optim.builder import Nlp, NlpBuilder
from stack.optim.exact_clearance import TermCounts, rows_function, stable_soft_min
from stack.optim.layout import BlockLayout

NZ = 5
"""Stage state size: (x_r, y_r, psi1, psi2, steer)."""
NU = 2
"""Stage input size: (v_r, steer_rate)."""
INF = np.inf


@dataclass(frozen=True, slots=True)
class OcpLayout:
    """Where each stage's variables and constraint rows sit in the flat vectors (read off the builder)."""

    z: np.ndarray
    """``[N + 1, 5]`` indices of the stage states in ``w``."""
    u: np.ndarray
    """``[N, 2]`` indices of the stage inputs in ``w``."""
    s: np.ndarray
    """``[N, 2]`` indices of the clearance slacks (car, trailer) of stages 1..N in ``w`` (``[0, 2]`` without)."""
    g_dyn: np.ndarray
    """``[N + 1, 5]`` rows of ``g``: the initial condition (row 0) and the continuity of stages 1..N."""
    g_path: np.ndarray
    """``[N, 1 + n_bodies]`` rows of ``g`` for stages 1..N: hitch angle, then the car's and trailer's clearance."""
    n_w: int
    """Number of decision variables."""
    n_g: int
    """Number of constraint rows."""

    @staticmethod
    def of(nlp: Nlp, horizon: int) -> "OcpLayout":
        """The layout of a problem built by :func:`build_tracking_ocp`."""
        v, r = nlp.variables, nlp.rows
        s = v.get("s", np.zeros((0, 2), dtype=int))
        path = np.concatenate([r["hitch"]] + ([r["clearance"]] if "clearance" in r else []), axis=1)
        return OcpLayout(v["z"], v["u"], s, r["dyn"], path, nlp.w.shape[0], nlp.g.shape[0])


def structured_rows(lay: OcpLayout) -> tuple[np.ndarray, list[int]]:
    """The rows in the stage-wise order of a structure-exploiting QP solver, ``[gap_0, path_0, gap_1, path_1, ...,
    path_N]`` (the initial condition left out: it is a bound there), and each stage's count of path rows.

    Stage k's path rows are those on its state, and on its controls: its input and, from stage 1 on, its slacks.
    The clearance rows of stage N are stage N - 1's, as its slacks are (see :func:`_declare_stage`).
    """
    n = lay.u.shape[0]
    clear = lay.g_path[n - 1, 1:]
    paths = [np.zeros(0, dtype=int)] + [lay.g_path[k - 1] for k in range(1, n)]
    paths[n - 1] = np.concatenate((paths[n - 1], clear))
    paths.append(lay.g_path[n - 1, :1])
    rows = [r for k in range(n) for r in (lay.g_dyn[k + 1], paths[k])] + [paths[n]]
    return np.concatenate(rows), [len(r) for r in paths]


def structured_controls(lay: OcpLayout) -> list[int]:
    """Each stage's count of "controls" for a structure-exploiting QP solver: the variables between its state and
    the next (its input and its clearance slacks; stage N - 1 also has stage N's, and stage N none)."""
    n, nu, ns = lay.u.shape[0], lay.u.shape[1], lay.s.shape[1] if lay.s.size else 0
    return [nu] + [nu + ns] * (n - 2) + [nu + 2 * ns] + [0] if n > 1 else [nu + ns, 0]


def parameter_layout(horizon: int, counts: TermCounts | None, n_moving: int = 0) -> BlockLayout:
    """The parameter vector: what changes from one solve to the next (no clearance blocks without ``counts``)."""
    n = horizon
    corners, points = (counts.corner_slots, counts.point_slots) if counts is not None else (0, 0)
    return BlockLayout.of(
        ("x0", (4,)),  # measured state
        ("steer0", ()),  # actuator angle now: the last command sent
        ("bias", ()),  # estimated steering bias added to the wheel angle [rad]
        ("gain", ()),  # estimated delivered-per-commanded speed
        ("rig", (RIG_SIZE,)),  # the rig believed (stack.optim.blocks.rig_values): a new rig compiles nothing
        ("dt", ()),  # the stage length, the control period [s]: a rig-scaled period compiles nothing either
        ("lengths", (2,)),  # the rig's hitch offset and trailer wheelbase as estimated now [m]
        ("plan_lengths", (2,)),  # the lengths the reference was planned with: where its trailer axle is meant [m]
        ("x_ref", (n + 1, 4)),  # reference states of stages 0..N
        ("u_ref", (n, 2)),  # reference inputs of stages 0..N-1
        ("corners", (n, corners, 3)),  # the bodies' corner models (g_x, g_y, a) of stages 1..N
        ("points", (n, points, 2)),  # the bodies' nearest obstacle vertices of stages 1..N
        ("shift", (n, 2 if counts is not None else 0)),  # soft-min shifts: each body's smallest term at the guess
        ("relax", (n, 2 if counts is not None else 0)),  # how much each body's row is relaxed (where the plan is closer)
        # predicted moving-obstacle discs (x, y, radius + clearance) of stages 1..N, n_moving per body
        ("moving", (n, 2 * n_moving, 3)),
    )


@dataclass(frozen=True, slots=True)
class TrackingOcp:
    """The discretised problem in CasADi SX, ready to hand to a solver backend."""

    w: Any
    """Decision vector (casadi.SX)."""
    p: Any
    """Parameter vector (casadi.SX)."""
    residuals: Any
    """Least-squares residuals r(w, p) (casadi.SX)."""
    linear_cost: np.ndarray
    """``[n_w]`` linear cost coefficients (the L1 slack price)."""
    g: Any
    """Constraint expressions (casadi.SX)."""
    lbw: np.ndarray
    """Lower variable bounds."""
    ubw: np.ndarray
    """Upper variable bounds."""
    lbg: np.ndarray
    """Lower constraint bounds."""
    ubg: np.ndarray
    """Upper constraint bounds."""
    layout: OcpLayout
    """Variable and row indices."""
    params: BlockLayout
    """Parameter blocks (:func:`parameter_layout`)."""
    counts: TermCounts | None
    """The exact clearance terms per body (None without clearance rows)."""
    dt: float
    """Stage length [s]."""

    @property
    def objective(self):
        """``0.5 |r|^2 + c' w`` (casadi.SX)."""
        return 0.5 * ca.sumsqr(self.residuals) + ca.dot(ca.DM(self.linear_cost), self.w)

    def nlp(self) -> dict:
        """The dict ``nlpsol`` takes."""
        return {"x": self.w, "p": self.p, "f": self.objective, "g": self.g}


@dataclass(frozen=True)
class _Stage:
    """What every stage's declarations read: the problem's parameters, weights and models."""

    vehicle: VehicleParams
    cfg: ControllerConfig
    params: BlockLayout
    p: Any
    model: ca.Function
    counts: TermCounts | None
    hitch_limit: float
    moving_slots: int
    tracking: ca.Function | None = None
    """:func:`_tracking_function`, once built."""
    clearance: ca.Function | None = None
    """:func:`_clearance_function`, once built (with clearance rows)."""
    moving: ca.Function | None = None
    """:func:`_moving_function`, once built (with moving slots)."""

    def view(self, name: str):
        return self.params.view(self.p, name)

    def weight(self, name: str) -> float:
        return float(np.sqrt(getattr(self.cfg, name)))


def _tracking_function(st: _Stage) -> ca.Function:
    """``(z[4], x_ref[4], rig[R], lengths[2], plan_lengths[2]) -> [6]``: trailer axle position and yaw, car position and
    yaw, against the reference. The rig's trailer axle is where the estimated ``lengths`` put it, the reference's
    where the plan meant it (its own lengths): once an estimate has moved, the tracker follows the planned trailer,
    not the planned car.

    Each per-stage term is one Function built once and called on every stage's symbols, which CasADi inlines in
    C++: building the same expressions stage by stage in Python took most of the problem's build (measured).
    """
    cm, lengths, planned = casadi_math(), ca.SX.sym("lengths", 2), ca.SX.sym("plan_lengths", 2)
    z, xr, rig = ca.SX.sym("z", 4), ca.SX.sym("x_ref", 4), rig_symbol()
    tx, ty = trailer_axle_xy(z[0], z[1], z[2], z[3], with_lengths(rig_from(rig), lengths), cm)
    rtx, rty = trailer_axle_xy(xr[0], xr[1], xr[2], xr[3], with_lengths(rig_from(rig), planned), cm)
    wt, wy, wc, wcy = (st.weight(n) for n in ("w_trailer_pos", "w_trailer_yaw", "w_car_pos", "w_car_yaw"))
    r = ca.vertcat(wt * (tx - rtx), wt * (ty - rty), wy * (z[3] - xr[3]), wc * (z[0] - xr[0]),
                   wc * (z[1] - xr[1]), wcy * (z[2] - xr[2]))
    return ca.Function("tracking_residuals", [z, xr, rig, lengths, planned], [r])


def _tracking_residuals(st: _Stage, z, k: int, scale: float) -> list:
    """:func:`_tracking_function` against reference stage ``k``, scaled by ``scale``."""
    r = scale * st.tracking(z[:4], st.view("x_ref")[:, k], st.view("rig"), st.view("lengths"), st.view("plan_lengths"))
    return [r[i] for i in range(r.shape[0])]


def _input_residuals(st: _Stage, z, u, k: int) -> list:
    """What the plant gets (bias and speed gain included) against the plan, and the steering rate.

    Comparing delivered rather than commanded inputs compensates an estimated bias instead of fighting it.
    """
    u_ref, bias, gain = st.view("u_ref"), st.view("bias"), st.view("gain")
    return [st.weight("w_speed") * (gain * u[0] - u_ref[0, k]), st.weight("w_steer") * (z[4] + bias - u_ref[1, k]),
            st.weight("w_steer_rate") * u[1]]


def _clearance_slacks(b: NlpBuilder, st: _Stage):
    """A stage's clearance slacks, one per body, with their L1 price and a small quadratic (see
    :func:`_clearance_rows`)."""
    w = st.cfg.w_clearance
    s = b.variable("s", 2, 0.0, INF, w)
    b.residuals(*(np.sqrt(0.1 * w) * s[i] for i in range(2)))
    return s


def _clearance_rows(b: NlpBuilder, st: _Stage, x, s, k: int) -> None:
    """One soft row per body at the rig pose ``x`` of stage ``k + 1``: its exact clearance beyond the margin, plus
    ``relax``, plus an L1-priced slack per body, at least 0.

    One row per body rather than per term: alongside a straight wall several terms of a body touch at once, more
    active rows than the body has degrees of freedom, and that degeneracy cost IPOPT tens of iterations and the
    QP solver its factorisation (measured with disc covers). A slack per body, not shared: a shared one left the
    RTI's QP degenerate when both rows were active. A small quadratic on the slacks beside the L1 price keeps the
    Gauss-Newton Hessian positive definite in every direction, which the active-set QP needs.
    """
    counts = st.counts
    corners = st.view("corners")[:, k * counts.corner_slots:(k + 1) * counts.corner_slots]
    points = st.view("points")[:, k * counts.point_slots:(k + 1) * counts.point_slots]
    rig, lengths = st.view("rig"), st.view("lengths")
    rows = st.clearance(x, corners, points, st.view("shift")[:, k], st.view("relax")[:, k], rig, lengths)
    if st.moving_slots:
        count = st.moving_slots
        rows = st.moving(x, st.view("moving")[:, 2 * k * count:2 * (k + 1) * count], rows, rig, lengths)
    b.rows("clearance", rows + s, 0.0, INF)


def _clearance_function(st: _Stage) -> ca.Function:
    """Both bodies' static row terms at one stage: ``(x[4], corners[3, 8 F], points[2, 2 K], shift[2], relax[2],
    rig[R], lengths[2]) -> [2]``, each body's exact clearance (:func:`stack.optim.exact_clearance.rows_function`, shifted) less the margin
    plus ``relax``."""
    counts = st.counts
    x, shift, relax = ca.SX.sym("x", 4), ca.SX.sym("shift", 2), ca.SX.sym("relax", 2)
    corners, points = ca.SX.sym("corners", 3, counts.corner_slots), ca.SX.sym("points", 2, counts.point_slots)
    rig, lengths = rig_symbol(), ca.SX.sym("lengths", 2)
    body = rows_function(counts, st.cfg.clearance_sharpness, shifted=True, geometry=True)(
        x, corners, points, shift, rig, lengths)
    # Not inlined: the generated code calls it (and its derivatives) at every stage instead of repeating its
    # expressions stage by stage, which made compiling the tracker three times as slow (measured 107 s).
    return ca.Function("stage_clearance", [x, corners, points, shift, relax, rig, lengths],
                       [body - st.cfg.clearance_margin + relax], {"never_inline": True})


def _moving_function(st: _Stage) -> ca.Function:
    """``(z[4], discs[3, 2 K], static[2], rig[R], lengths[2]) -> [2]``: each body's row term ``static`` soft-min joined with its soft-min
    gap to its K predicted moving discs (the car's K, then the trailer's).

    One row per body for both kinds, not rows of their own: the QP keeps its size and sparsity (the same stage
    variables enter), so moving obstacles cost function evaluations only. The log-sum-exp of a union is the
    log-sum-exp of the two parts' soft-mins, so joining keeps the static term as it was where no moving obstacle
    is near. A body's gap to a disc is its rectangle's smooth distance to the centre
    (:func:`stack.core.footprint.body_point_gaps`), one term per disc: over the rig's disc cover it was fourteen,
    and the generated code took minutes to compile (measured). Each body has slots of its own, filled with the
    discs nearest to it (:func:`stack.control.prediction.nearest_discs`): a passing car's six discs over both
    bodies made the solve twice as slow as without it (bench/nmpc_moving.py).

    Both soft-mins are shifted by their own smallest term, not by a parameter: an obstacle tens of metres away at
    the guess and near the rig at a trial point of IPOPT's line search put a parameter shift out of the
    exponential's range (infinite rows and NaN derivatives, measured). The expression does not depend on the
    shift, so its derivatives are exact whichever term the minimum picks.
    """
    count, sharp, cm = st.moving_slots, st.cfg.clearance_sharpness, casadi_math()
    z, discs, static = ca.SX.sym("z", 4), ca.SX.sym("discs", 3, 2 * count), ca.SX.sym("static", 2)
    rig, lengths = rig_symbol(), ca.SX.sym("lengths", 2)
    # One call over all slots as vectors: the bodies' frames (the trailer axle, the sines) are built once per stage,
    # not once per disc; each body's gaps to the other body's slots are left out of the graph.
    both = body_point_gaps(z[0], z[1], z[2], z[3], discs[0, :].T, discs[1, :].T,
                           with_lengths(rig_from(rig), lengths), cm)
    out = []
    for body in range(2):
        own = range(body * count, (body + 1) * count)
        gaps = [both[body][j] - discs[2, j] for j in own]
        out.append(stable_soft_min([static[body], stable_soft_min(gaps, sharp)], sharp))
    return ca.Function("moving_join", [z, discs, static, rig, lengths], [ca.vertcat(*out)])


def _declare_stage(b: NlpBuilder, st: _Stage, z_prev, k: int):
    """Stage ``k``: its input, the next state with its continuity row, residuals and path rows; returns that state.

    The last stage declares its clearance slacks before its state and writes its clearance rows on the model's
    next state rather than on the state variable (equal wherever the continuity row holds): its rows and slacks
    then belong to stage N - 1, where a structure-exploiting QP solver takes them as stage N - 1's constraints and
    controls. HPIPM through CasADi takes no controls at the last stage, and a slack is one
    (:class:`stack.control.solvers.GaussNewtonSqpBackend`).
    """
    veh, n = st.vehicle, st.cfg.horizon
    u = b.variable("u", NU, [-veh.max_speed, -veh.max_steer_rate], [veh.max_speed, veh.max_steer_rate])
    steer_cmd = z_prev[4] + st.view("dt") * u[1]
    x_next = st.model(z_prev[:4], z_prev[4], u[0], steer_cmd, st.view("bias"), st.view("gain"), st.view("rig"),
                      st.view("lengths"), st.view("dt"))
    last = k == n - 1
    s = _clearance_slacks(b, st) if st.counts is not None and last else None
    z = b.variable("z", NZ, [-INF] * 4 + [-veh.max_steer], [INF] * 4 + [veh.max_steer])
    if st.counts is not None and not last:
        s = _clearance_slacks(b, st)
    b.rows("dyn", z - ca.vertcat(x_next, steer_cmd), 0.0, 0.0)
    b.residuals(*_input_residuals(st, z, u, k))
    b.residuals(*_tracking_residuals(st, z, k + 1, float(np.sqrt(st.cfg.w_terminal)) if last else 1.0))
    b.rows("hitch", z[2] - z[3], -st.hitch_limit, st.hitch_limit)
    if st.counts is not None:
        _clearance_rows(b, st, x_next if last else z[:4], s, k)
    return z


def build_tracking_ocp(vehicle: VehicleParams, cfg: ControllerConfig, counts: TermCounts | None = None, *,
                       moving_slots: int = 0) -> TrackingOcp:
    """Discretise the tracking problem once; every per-step quantity is a parameter.

    Without ``counts`` there are no clearance rows. With them each body's row is its exact clearance from the map
    (:mod:`stack.optim.exact_clearance`), whose terms the tracker finds at its warm start each step and passes in
    as parameters. ``relax`` (a parameter, >= 0) lets the tracker ask no more clearance than the plan itself has
    at that time (see :class:`stack.control.nmpc.NmpcTracker`). The soft-min reads low by ln(2)/sharpness where
    two terms tie, which acts as extra margin.

    ``moving_slots`` (with ``counts``) is how many predicted moving-obstacle discs each body's clearance row keeps
    clear of at each stage (:mod:`stack.control.prediction`); their positions are parameters, so the rows vary in
    time.
    """
    use_clearance = counts is not None
    if moving_slots and not use_clearance:
        raise ValueError("moving obstacles need the clearance rows")
    params = parameter_layout(cfg.horizon, counts, moving_slots)
    p = ca.SX.sym("p", params.size)
    st = _Stage(vehicle, cfg, params, p, stage_model(None, cfg.substeps, geometry=True), counts,
                hitch_limit(vehicle),
                moving_slots)
    st = dataclasses.replace(st, tracking=_tracking_function(st),
                             clearance=_clearance_function(st) if use_clearance else None,
                             moving=_moving_function(st) if moving_slots else None)
    b = NlpBuilder()
    z = b.variable("z", NZ, -INF, INF)
    b.rows("dyn", z - ca.vertcat(st.view("x0"), st.view("steer0")), 0.0, 0.0)
    for k in range(cfg.horizon):
        z = _declare_stage(b, st, z, k)
    nlp = b.build()
    return TrackingOcp(nlp.w, p, nlp.residuals, nlp.linear_cost, nlp.g, nlp.lbw, nlp.ubw, nlp.lbg, nlp.ubg,
                       OcpLayout.of(nlp, cfg.horizon), params, counts, cfg.dt)
