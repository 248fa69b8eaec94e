"""The tracking optimal-control problem as data: variables, parameters, residuals, constraints and bounds.

Multiple shooting over ``N`` stages of ``dt`` with the core model (:func:`stack.core.kinematics.symbolic_rhs`)
integrated by RK4 with a few sub-steps. Stage state ``z = (x_r, y_r, psi1, psi2, delta)`` carries the steer
command ``delta`` as a state; the stage input ``u = (v_r, delta_rate)``. Within stage ``k`` the plant is
assumed to hold ``delta_{k+1} = delta_k + dt * delta_rate_k``, the command sent for that period (a
zero-order hold, as the loop applies commands), so the rate bound is the actuator's rate limit between
consecutive commands.

The cost is ``0.5 |r(w, p)|^2 + c' w``: least-squares residuals (so SQP/RTI can use a Gauss-Newton Hessian)
plus the L1 price of the clearance slacks. Nothing here knows about a particular solver.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from stack.control.discs import DiscCover, disc_centres
from stack.core.config import ControllerConfig
from stack.core.grid import DistanceField
from stack.core.kinematics import casadi_math, symbolic_rhs, trailer_axle_xy
from stack.core.vehicle import VehicleParams

NZ = 5
"""Stage state size: (x_r, y_r, psi1, psi2, delta_cmd)."""
NU = 2
"""Stage input size: (v_r, delta_rate)."""


@dataclass(frozen=True, slots=True)
class OcpLayout:
    """Where each stage's variables, constraint rows and parameters sit in the flat vectors."""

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


@dataclass(frozen=True, slots=True)
class ParameterLayout:
    """Offsets of the parameter blocks in ``p``."""

    horizon: int
    """N."""
    n_affine: int = 0
    """Discs whose clearance comes in as an affine model per stage (0: no clearance, or an interpolant)."""
    n_bodies: int = 0
    """Bodies with a clearance row per stage (2 with clearance, else 0)."""
    steer0: int = 4
    """Steer command in force now (the last one sent)."""
    bias: int = 5
    """Steering bias added to the command in the model [rad]."""
    speed_gain: int = 6
    """Delivered speed per commanded speed (1 + speed scale error)."""
    n_fixed: int = 7
    """Size of the blocks before the reference window."""

    @property
    def x0(self) -> slice:
        """Measured state (x_r, y_r, psi1, psi2)."""
        return slice(0, 4)

    @property
    def x_ref(self) -> slice:
        """``(N + 1) * 4`` reference states, stage-major."""
        return slice(self.n_fixed, self.n_fixed + 4 * (self.horizon + 1))

    @property
    def u_ref(self) -> slice:
        """``N * 2`` reference inputs, stage-major."""
        start = self.x_ref.stop
        return slice(start, start + 2 * self.horizon)

    @property
    def clearance(self) -> slice:
        """``N * n_affine * 3`` affine clearance models ``(g_x, g_y, a)``, clearance ~ g . c + a, stages 1..N."""
        start = self.u_ref.stop
        return slice(start, start + 3 * self.horizon * self.n_affine)

    @property
    def clearance_shift(self) -> slice:
        """``N * n_bodies`` offsets that keep the soft-min's exponentials in range (any value near the min)."""
        start = self.clearance.stop
        return slice(start, start + self.horizon * self.n_bodies)

    @property
    def clearance_relax(self) -> slice:
        """``N * n_bodies`` amounts by which each body's clearance row is relaxed (where the plan is closer)."""
        start = self.clearance_shift.stop
        return slice(start, start + self.horizon * self.n_bodies)

    @property
    def size(self) -> int:
        """Length of ``p``."""
        return self.clearance_relax.stop

    def pack(self, x0: np.ndarray, steer0: float, bias: float, speed_gain: float, x_ref: np.ndarray,
             u_ref: np.ndarray, clearance: np.ndarray | None = None,
             clearance_shift: np.ndarray | None = None, clearance_relax: np.ndarray | None = None) -> np.ndarray:
        """The parameter vector for one solve; ``clearance`` ``[N, n_affine, 3]``, the other two ``[N, 2]``."""
        p = np.empty(self.size)
        p[self.x0] = x0
        p[self.steer0] = steer0
        p[self.bias] = bias
        p[self.speed_gain] = speed_gain
        p[self.x_ref] = np.asarray(x_ref, dtype=float).reshape(-1)
        p[self.u_ref] = np.asarray(u_ref, dtype=float).reshape(-1)
        if self.n_affine:
            p[self.clearance] = np.asarray(clearance, dtype=float).reshape(-1)
        if self.n_bodies:
            p[self.clearance_shift] = np.asarray(clearance_shift, dtype=float).reshape(-1)
            p[self.clearance_relax] = np.asarray(clearance_relax, dtype=float).reshape(-1)
        return p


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
    params: ParameterLayout
    """Parameter offsets."""
    cover: DiscCover | None
    """Discs used for clearance (None without a distance field)."""
    dt: float
    """Stage length [s]."""

    @property
    def objective(self):
        """``0.5 |r|^2 + c' w`` (casadi.SX)."""
        return 0.5 * ca.sumsqr(self.residuals) + ca.dot(ca.DM(self.linear_cost), self.w)

    def nlp(self) -> dict:
        """The dict ``nlpsol`` takes."""
        return {"x": self.w, "p": self.p, "f": self.objective, "g": self.g}


def distance_interpolant(field: DistanceField, method: str = "linear"):
    """A CasADi function ``(x, y) -> clearance`` interpolating the distance field between cell centres."""
    ny, nx = field.distance.shape
    xs = field.origin[0] + (np.arange(nx) + 0.5) * field.resolution
    ys = field.origin[1] + (np.arange(ny) + 0.5) * field.resolution
    # CasADi wants the first grid axis varying fastest; the field is [iy, ix], so C order does that.
    return ca.interpolant("clearance", method, [xs, ys], np.asarray(field.distance, dtype=float).ravel(order="C"))


def rk4_integrate(f, x, u, h, substeps: int):
    """``substeps`` RK4 steps of ``f(x, u)`` over ``h`` with ``u`` held (``h`` may be symbolic)."""
    step = h / substeps
    for _ in range(substeps):
        k1 = f(x, u)
        k2 = f(x + 0.5 * step * k1, u)
        k3 = f(x + 0.5 * step * k2, u)
        k4 = f(x + step * k3, u)
        x = x + step / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def discrete_model(p: VehicleParams, dt: float, substeps: int):
    """``F(x[4], v_cmd, delta_cmd, bias, speed_gain) -> x+``: one control period of the core model, RK4."""
    f = symbolic_rhs(p).f
    x = ca.SX.sym("x", 4)
    v, d, b, k = ca.SX.sym("v"), ca.SX.sym("delta"), ca.SX.sym("bias"), ca.SX.sym("gain")
    x_next = rk4_integrate(f, x, ca.vertcat(k * v, d + b), dt, substeps)
    return ca.Function("F", [x, v, d, b, k], [x_next], ["x", "v", "delta", "bias", "gain"], ["x_next"])


def soft_min(values, shift, sharpness: float):
    """``shift - log(sum(exp(-k (v - shift)))) / k``: a smooth lower bound of ``min(values)``, within ln(n)/k."""
    return shift - ca.log(sum(ca.exp(-sharpness * (v - shift)) for v in values)) / sharpness


def build_tracking_ocp(vehicle: VehicleParams, cfg: ControllerConfig, cover: DiscCover | None = None, *,
                       substeps: int = 2, interpolated_field: DistanceField | None = None,
                       sharpness: float = 25.0) -> TrackingOcp:
    """Discretise the tracking problem once; every per-step quantity is a parameter.

    Without ``cover`` there are no clearance rows. With it, each stage gets one soft clearance row per body,
    ``soft_min_j(clearance_j - r_j - margin) + relax + s >= 0`` with a slack per stage and body priced L1
    by ``w_clearance`` (a slack shared by both rows left the QP solver of the RTI backend degenerate when both
    were active); ``relax`` (a parameter, >= 0) lets the tracker ask no more clearance than the plan
    itself has at that time (see :class:`NmpcTracker`). One row per body rather than per disc: alongside a straight wall all discs of a body
    touch at once, more active rows than the body has degrees of freedom, and that degeneracy cost IPOPT
    tens of iterations and the QP solver its factorisation (measured). The soft-min (``sharpness`` [1/m])
    under-estimates the closest disc by at most ln(n)/sharpness, which acts as extra margin.

    Each disc's clearance is by default an affine model passed in as parameters (the tracker linearises
    the distance field at the warm start each step); with ``interpolated_field`` it is instead a CasADi
    interpolant of that field inside the problem, exact but measured about twice as slow per IPOPT solve
    (every disc is an external call with its own Jacobian and Hessian), while the warm start moves the discs
    by centimetres, where the affine model of a distance field is accurate.
    """
    n, dt = cfg.horizon, cfg.dt
    cm = casadi_math()
    use_clearance = cover is not None
    interp = distance_interpolant(interpolated_field) if use_clearance and interpolated_field is not None else None
    n_discs = cover.count if use_clearance else 0
    pl = ParameterLayout(n, n_discs if interp is None else 0, 2 if use_clearance else 0)
    p = ca.SX.sym("p", pl.size)
    x0, steer0, bias, gain = p[pl.x0], p[pl.steer0], p[pl.bias], p[pl.speed_gain]
    x_ref = ca.reshape(p[pl.x_ref], 4, n + 1)  # column k = stage k
    u_ref = ca.reshape(p[pl.u_ref], 2, n)
    affine = ca.reshape(p[pl.clearance], 3, n * pl.n_affine) if pl.n_affine else None
    shift = ca.reshape(p[pl.clearance_shift], 2, n) if use_clearance else None
    relax = ca.reshape(p[pl.clearance_relax], 2, n) if use_clearance else None
    n_car = len(cover.car_offsets) if use_clearance else 0

    F = discrete_model(vehicle, dt, substeps)
    wq = {k: np.sqrt(getattr(cfg, k)) for k in ("w_trailer_pos", "w_trailer_yaw", "w_car_pos", "w_car_yaw",
                                                "w_speed", "w_steer", "w_steer_rate")}
    w_term = np.sqrt(cfg.w_terminal)
    # A small quadratic on the slacks beside the L1 price keeps the Gauss-Newton Hessian positive definite
    # in every direction, which the active-set QP of the RTI backend needs; the L1 term stays dominant.
    w_slack_quad = np.sqrt(0.1 * cfg.w_clearance)

    w_parts, lbw, ubw, lin = [], [], [], []
    g_parts, lbg, ubg = [], [], []
    z_idx = np.zeros((n + 1, NZ), dtype=int)
    u_idx = np.zeros((n, NU), dtype=int)
    s_idx = np.zeros((n if use_clearance else 0, 2), dtype=int)
    g_dyn = np.zeros((n + 1, NZ), dtype=int)
    g_path = np.zeros((n, 1 + pl.n_bodies), dtype=int)
    nw = ng = 0
    res = []

    def add_var(name: str, size: int, lo, hi, c=0.0):
        nonlocal nw
        v = ca.SX.sym(name, size)
        w_parts.append(v)
        lbw.extend(np.broadcast_to(lo, size))
        ubw.extend(np.broadcast_to(hi, size))
        lin.extend(np.broadcast_to(c, size))
        idx = np.arange(nw, nw + size)
        nw += size
        return v, idx

    def add_rows(expr, lo, hi):
        nonlocal ng
        size = expr.shape[0]
        g_parts.append(expr)
        lbg.extend(np.broadcast_to(lo, size))
        ubg.extend(np.broadcast_to(hi, size))
        idx = np.arange(ng, ng + size)
        ng += size
        return idx

    def state_residuals(z, k, scale):
        xr = x_ref[:, k]
        tx, ty = trailer_axle_xy(z[0], z[1], z[2], z[3], vehicle, cm)
        rtx, rty = trailer_axle_xy(xr[0], xr[1], xr[2], xr[3], vehicle, cm)
        return [scale * wq["w_trailer_pos"] * (tx - rtx), scale * wq["w_trailer_pos"] * (ty - rty),
                scale * wq["w_trailer_yaw"] * (z[3] - xr[3]),
                scale * wq["w_car_pos"] * (z[0] - xr[0]), scale * wq["w_car_pos"] * (z[1] - xr[1]),
                scale * wq["w_car_yaw"] * (z[2] - xr[2])]

    inf = np.inf
    z_lo = np.array([-inf, -inf, -inf, -inf, -vehicle.max_steer])
    z_hi = -z_lo
    u_lo = np.array([-vehicle.max_speed, -vehicle.max_steer_rate])
    u_hi = -u_lo

    z_prev, idx = add_var("z0", NZ, -inf, inf)
    z_idx[0] = idx
    g_dyn[0] = add_rows(z_prev - ca.vertcat(x0, steer0), 0.0, 0.0)
    for k in range(n):
        u, u_idx[k] = add_var(f"u{k}", NU, u_lo, u_hi)
        delta_cmd = z_prev[4] + dt * u[1]
        x_next = F(z_prev[:4], u[0], delta_cmd, bias, gain)
        z, z_idx[k + 1] = add_var(f"z{k + 1}", NZ, z_lo, z_hi)
        g_dyn[k + 1] = add_rows(z - ca.vertcat(x_next, delta_cmd), 0.0, 0.0)
        # Input residuals compare what the plant gets (bias and speed gain included) with the plan, so an
        # estimated bias is compensated rather than fought by the steer weight.
        res += [wq["w_speed"] * (gain * u[0] - u_ref[0, k]), wq["w_steer"] * (z[4] + bias - u_ref[1, k]),
                wq["w_steer_rate"] * u[1]]
        res += state_residuals(z, k + 1, w_term if k == n - 1 else 1.0)
        rows = [add_rows(z[2] - z[3], -vehicle.max_hitch, vehicle.max_hitch)]
        if use_clearance:
            s, s_idx[k] = add_var(f"s{k + 1}", 2, 0.0, inf, cfg.w_clearance)
            res += [w_slack_quad * s[0], w_slack_quad * s[1]]
            xs, ys = disc_centres(z[0], z[1], z[2], z[3], cover, vehicle, cm)
            if interp is not None:
                d = [interp(ca.vertcat(xs[j], ys[j])) for j in range(n_discs)]
            else:
                a = affine[:, k * n_discs:(k + 1) * n_discs]
                d = [a[0, j] * xs[j] + a[1, j] * ys[j] + a[2, j] for j in range(n_discs)]
            gap = [d[j] - float(cover.radii[j]) - cfg.clearance_margin for j in range(n_discs)]
            rows.append(add_rows(ca.vertcat(soft_min(gap[:n_car], shift[0, k], sharpness),
                                            soft_min(gap[n_car:], shift[1, k], sharpness)) + relax[:, k] + s,
                                 0.0, inf))
        g_path[k] = np.concatenate(rows)
        z_prev = z

    layout = OcpLayout(z_idx, u_idx, s_idx, g_dyn, g_path, nw, ng)
    for a in (z_idx, u_idx, s_idx, g_dyn, g_path):
        a.setflags(write=False)
    arrays = [np.asarray(a, dtype=float) for a in (lin, lbw, ubw, lbg, ubg)]
    for a in arrays:
        a.setflags(write=False)
    lin_a, lbw_a, ubw_a, lbg_a, ubg_a = arrays
    return TrackingOcp(ca.vertcat(*w_parts), p, ca.vertcat(*res), lin_a, ca.vertcat(*g_parts), lbw_a, ubw_a,
                       lbg_a, ubg_a, layout, pl, cover if use_clearance else None, dt)
