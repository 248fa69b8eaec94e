"""Affine clearance models of a disc cover at every stage at once, on generated code (the NMPC's linearisation).

The tracker linearises the distance field at its warm start every control period: each disc's clearance gradient
(a central difference over one cell each way) and value at N stages, and the gaps of the plan's discs. Written
in numpy (:func:`stack.optim.blocks.linearise_disc_clearance`) that is some sixty array operations on small arrays,
whose per-call overhead made it a third of a real-time iteration (measured). Here the same numbers come from two
generated functions around one numpy gather:

1. ``locate``: states -> disc centres, in metres and in grid coordinates;
2. numpy: the cell of every centre and its offset within it, and one ``take`` of the four cells around each
   centre from a per-field table of the field and its central differences at the cell centres (bilinear
   interpolation is linear in the cell values, so the interpolated central difference of the field equals the
   central difference of the interpolated field wherever no lookup meets the map's edge);
3. ``evaluate``: the four cells around each centre -> affine models, disc gaps, and each body's soft-min and
   smallest gap.

Where a centre is within a cell of the map's edge (or a state is not finite), the edge rules of the lookup would
differ from the tabulated gradient, so that step takes the numpy path instead, which follows them exactly.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from stack.core.footprint import DiscCover
from stack.core.grid import DistanceField
from stack.core.kinematics import casadi_math
from stack.core.vehicle import VehicleParams
from stack.optim.blocks import body_soft_min_and_min_np, linearise_disc_clearance
from stack.optim.buffered import BufferedFunction
from stack.optim.compiled import CodeCache


def field_table(field: DistanceField) -> np.ndarray:
    """``[ny * nx, 3]`` per cell centre (row-major cells): the field, and its central differences over one cell each
    way along x and y (0 on the edge cells, which :class:`DiscLinearisation` never reads for a gradient)."""
    d = np.asarray(field.distance, dtype=float)
    h2 = 2.0 * field.resolution
    gx, gy = np.zeros_like(d), np.zeros_like(d)
    gx[:, 1:-1] = (d[:, 2:] - d[:, :-2]) / h2
    gy[1:-1, :] = (d[2:, :] - d[:-2, :]) / h2
    table = np.ascontiguousarray(np.stack((d, gx, gy), axis=-1).reshape(-1, 3))
    table.setflags(write=False)
    return table


class DiscLinearisation:
    """Every disc's affine clearance model at ``horizon`` states, and body gaps there and at as many other states.

    Built once per (vehicle, cover, horizon, margin, sharpness) and independent of the map (the field comes in
    as :func:`field_table` and its grid). ``code`` compiles the two functions once; without it, or when they
    could not be compiled, every call takes the numpy path, which is as fast as the interpreted functions
    (measured). It owns its evaluation buffers, so it is not re-entrant: one caller at a time.
    """

    def __init__(self, vehicle: VehicleParams, cover: DiscCover, horizon: int, margin: float, sharpness: float,
                 code: CodeCache | None = None) -> None:
        self.vehicle, self.cover, self.horizon = vehicle, cover, horizon
        self.margin, self.sharpness = margin, sharpness
        self._locate = self._evaluate = None
        if code is not None:
            locate, evaluate = _functions(vehicle, cover, horizon, margin, sharpness)
            compiled = code.function("clearance_locate", locate), code.function("clearance_evaluate", evaluate)
            if compiled[0] is not locate and compiled[1] is not evaluate:  # the cache hands back f itself uncompiled
                self._locate, self._evaluate = (BufferedFunction(f) for f in compiled)

    @property
    def compiled(self) -> bool:
        """True when calls run on generated code (else on the numpy blocks)."""
        return self._locate is not None

    def __call__(self, field: DistanceField, table: np.ndarray, states: np.ndarray,
                 also_at: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """For ``states[N, 4]`` and ``also_at[N, 4]``: the models ``[N, D, 3]`` (as
        :func:`stack.optim.blocks.linearise_clearance` gives them at the disc centres of ``states``), each body's
        soft-min of its disc gaps beyond radius and margin ``[N, 2]`` and its smallest gap ``[N, 2]`` at ``states``,
        and the soft-min gaps at ``also_at`` ``[N, 2]``. ``table`` is :func:`field_table` of ``field``."""
        if self._locate is None:
            return self._numpy(field, states, also_at)
        n, d = self.horizon, self.cover.count
        ny, nx = field.distance.shape
        grid = (field.origin[0], field.origin[1], 1.0 / field.resolution, nx, ny)
        g, cx, cy, near_edge = self._locate(np.concatenate((states, also_at)), grid)
        if near_edge[0] != 0.0:  # a non-finite state counts as near the edge
            return self._numpy(field, states, also_at)
        # Every centre lies a cell or more inside the map, so truncation is the floor. The four cells of each
        # centre, three channels each, by ``take`` of whole table rows (fancy indexing of rows, or of the flat
        # table by twelve indices per centre, cost two to four times as much, measured).
        m = 2 * n * d
        cell = g.astype(np.intp)  # x of every centre, then y
        offset = g - cell
        cells = (cell[m:] * nx + cell[:m])[:, None] + np.array([0, 1, nx, nx + 1])
        corners = np.take(table, cells.ravel(), axis=0)  # [2 N D * 4, 3]: centre, then corner
        models, soft, low = self._evaluate(corners, offset[:m], offset[m:], cx, cy)
        return models.reshape(n, d, 3), soft[:2 * n].reshape(n, 2), low.reshape(n, 2), soft[2 * n:].reshape(n, 2)

    def _numpy(self, field: DistanceField, states: np.ndarray, also_at: np.ndarray):
        """The same numbers from the numpy blocks, which follow the lookup's edge rules everywhere."""
        models, gap, other = linearise_disc_clearance(field, self.cover, self.vehicle, states, also_at, self.margin)
        soft, low = body_soft_min_and_min_np(np.stack((gap, other)), len(self.cover.car_offsets), self.sharpness)
        return models, soft[0], low[0], soft[1]


def _functions(vehicle: VehicleParams, cover: DiscCover, horizon: int, margin: float,
               sharpness: float) -> tuple[ca.Function, ca.Function]:
    """``locate`` and ``evaluate`` (see the module docstring) over ``2 horizon`` states: a kernel for one state,
    mapped over the states (generated code is then one small loop, quick to compile and to run)."""
    n, d, n_car = horizon, cover.count, len(cover.car_offsets)
    # locate, one state: (x_r, y_r, psi1, psi2), grid (x0, y0, 1 / resolution, nx, ny) -> per disc its centre in
    # grid coordinates (cell centres at integers) and in metres, and how many of its centres lie less than a cell
    # inside the map (where a lookup of its stencil would meet the edge). Written without libm calls, which the
    # generated code does not inline and which cost most of this kernel's time (measured: floor for the cells,
    # 16 of 32 us, is left to numpy; a count of comparisons instead of their fmin, 34 -> 16 us).
    x, grid = ca.SX.sym("x", 4), ca.SX.sym("grid", 5)
    xs, ys = cover.centres_xy(x[0], x[1], x[2], x[3], vehicle, casadi_math())
    cx, cy = ca.vertcat(*xs), ca.vertcat(*ys)  # [D]
    gx = (cx - grid[0]) * grid[2] - 0.5
    gy = (cy - grid[1]) * grid[2] - 0.5
    # Written as "not inside" so that a NaN centre counts too (every comparison with NaN is false).
    inside = ca.logic_and(ca.logic_and(gx >= 1, gx <= grid[3] - 2), ca.logic_and(gy >= 1, gy <= grid[4] - 2))
    near_edge = ca.sum1(ca.logic_not(inside))
    one = ca.Function("locate_one", [x, grid], [gx, gy, cx, cy, near_edge])
    many = one.map(2 * n)
    states, grid_mx = ca.MX.sym("states", 4, 2 * n), ca.MX.sym("grid", 5)
    gxs, gys, cxs, cys, near = many(states, ca.repmat(grid_mx, 1, 2 * n))
    locate = ca.Function("clearance_locate", [states, grid_mx],
                         [ca.vertcat(ca.vec(gxs), ca.vec(gys)), ca.vec(cxs), ca.vec(cys), ca.sum2(near)],
                         ["states", "grid"], ["grid_xy", "cx", "cy", "near_edge"])
    # evaluate, one state: the four cells (ix, iy), (ix+1, iy), (ix, iy+1), (ix+1, iy+1) around each disc centre,
    # three channels each (field, d/dx, d/dy), blended as the field's own bilinear lookup blends them.
    corners, ax, ay = ca.SX.sym("corners", 12, d), ca.SX.sym("fx", d), ca.SX.sym("fy", d)
    px, py = ca.SX.sym("cx", d), ca.SX.sym("cy", d)

    def lerp(channel: int):
        c = [corners[3 * k + channel, :].T for k in range(4)]
        return (c[0] * (1.0 - ax) + c[1] * ax) * (1.0 - ay) + (c[2] * (1.0 - ax) + c[3] * ax) * ay

    value, dx, dy = lerp(0), lerp(1), lerp(2)
    models = ca.horzcat(dx, dy, value - dx * px - dy * py).T  # [3, D]: column = disc
    gaps = value - ca.DM(cover.radii + margin)
    soft, low = [], []
    for rows in (range(n_car), range(n_car, d)):
        g = gaps[list(rows)]
        least = g[0]
        for j in range(1, g.shape[0]):  # if_else, not fmin: inline code instead of a libm call
            least = ca.if_else(g[j] < least, g[j], least)
        soft.append(least - ca.log(ca.sum1(ca.exp(-sharpness * (g - least)))) / sharpness)
        low.append(least)
    one = ca.Function("evaluate_one", [corners, ax, ay, px, py], [ca.vec(models), ca.vertcat(*soft), ca.vertcat(*low)])
    many = one.map(2 * n)
    c_mx, fx_mx, fy_mx = ca.MX.sym("corners", 12, 2 * n * d), ca.MX.sym("fx", d, 2 * n), ca.MX.sym("fy", d, 2 * n)
    cx_mx, cy_mx = ca.MX.sym("cx", d, 2 * n), ca.MX.sym("cy", d, 2 * n)
    m_all, soft_all, low_all = many(c_mx, fx_mx, fy_mx, cx_mx, cy_mx)
    evaluate = ca.Function("clearance_evaluate", [c_mx, fx_mx, fy_mx, cx_mx, cy_mx],
                           [ca.vec(m_all[:, :n]), ca.vec(soft_all), ca.vec(low_all[:, :n])],
                           ["corners", "fx", "fy", "cx", "cy"], ["models", "soft", "least"])
    return locate, evaluate
