"""The search's inner loops in one CasADi call each: virtual-steer rollouts of several branches at once.

:func:`stack.planning.primitives.drive` steps all branches of a node together in numpy, but each sample is
still a dozen small array operations, and the profile of the search on the bench grids put more than half
its time there (Python overhead on arrays of a few branches). :class:`DriveKernel` is the same rollout
under virtual steering, written once over the CasADi math namespace from the same model functions
(:func:`~stack.planning.primitives.reverse_command` at every sample, the front steer clipped to its limit and
held over the sample, the one rig model's RK4),
mapped over a fixed number of branches and a fixed chunk of samples, and evaluated in one call per chunk:

- a node's reverse primitives (:meth:`DriveKernel.primitives`): one call;
- a goal connection's Dubins words (:meth:`DriveKernel.schedule`): one call per chunk of samples, the
  words padded to the kernel's width;
- a node's forward primitives (:class:`ForwardKernel`, the car leading at constant front steer): one call.

The rig and the sample period are inputs of every kernel (bound once per kernel, :class:`BufferedFunction`'s
``bound``), not constants of its code: a rig never seen before loads the code compiled for any other.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from stack.core.bounded_cache import BoundedCache
from stack.core.kinematics import casadi_math
from stack.core.rig import hold_vector
from stack.core.vehicle import VehicleParams
from stack.optim.blocks import rig_from, rig_symbol, rig_values
from stack.optim.buffered import BufferedFunction
from stack.optim.compiled import CodeCache
from stack.planning.line_shot import LineKernel
from stack.planning.primitives import STEER_TOLERANCE, Rollout, primitive_steer_range, reverse_command, reverse_law


def _drive_step() -> ca.Function:
    """One sample at virtual steer ``delta_t`` and trailer speed ``v_t`` (``active`` 0 stands still):
    ``(x[4], delta_t, v_t, active, peak, rig[R], law[2], dt) -> (x+, u[2], peak+)``, ``peak`` the largest front
    steer asked for, ``law`` :func:`~stack.planning.primitives.reverse_law`.

    One Function called on every sample's symbols, which CasADi inlines in C++ (built in Python sample by sample,
    the kernel's build cost every run a quarter of a second, measured).
    """
    m = casadi_math()
    x, delta_t, v_t, active, peak, dt = (ca.SX.sym(n, k) for n, k in (("x", 4), ("delta_t", 1), ("v_t", 1),
                                                                      ("active", 1), ("peak", 1), ("dt", 1)))
    rig, law = rig_symbol(), ca.SX.sym("law", 2)
    p = rig_from(rig)
    v_r, steer = reverse_command(x[2] - x[3], v_t, delta_t, p, m, law)
    v_r = active * v_r
    peak_next = ca.fmax(peak, active * ca.fabs(steer))
    steer = m.clip(steer, -p.max_steer, p.max_steer)
    return ca.Function("drive_step", [x, delta_t, v_t, active, peak, rig, law, dt],
                       [hold_vector(x, v_r, steer, dt, p, m), ca.vertcat(v_r, steer), peak_next])


@dataclass(frozen=True, slots=True)
class DriveKernel:
    """``width`` branches of ``chunk`` samples each per call, under per-sample virtual steer and speed."""

    function: BufferedFunction
    """``(x0[4, W], delta_t[C, W], v_t[C, W], active[C, W]) -> (x[4, W C], u[2, W C], steer_peak[1, W])`` (the rig
    and the period bound)."""
    held: BufferedFunction
    """``(x0[4], delta_t[W], v_t) -> (x[4, W (C + 1)], u[2, W C], steer_peak[1, W])``: every branch from the same
    state at its own constant virtual steer and one speed, each branch's block starting with ``x0`` (a node's
    primitives, without spreading its arguments over the chunk first)."""
    steered: BufferedFunction
    """``(x0[4], v_t) -> (x, u, steer_peak, delta_t[1, W], band)``: :attr:`held` at the node's own virtual-steer
    set, found in the call (:func:`~stack.planning.primitives.virtual_steer_set` of the hitch of ``x0``); ``band``
    is the width of the admissible range, negative where there is none."""
    width: int
    """Branches per call W."""
    chunk: int
    """Samples per call C."""
    max_steer: float
    """The front steer limit [rad]."""

    @staticmethod
    def build(p: VehicleParams, dt: float, chunk: int, width: int, code: CodeCache | None = None) -> "DriveKernel":
        """The kernel of ``width`` branches of ``chunk`` samples of ``dt``, on generated C from ``code`` when
        given."""
        m = casadi_math()
        x0, rig, law, period = ca.SX.sym("x0", 4), rig_symbol(), ca.SX.sym("law", 2), ca.SX.sym("dt")
        delta_t, v_t, active = ca.SX.sym("delta_t", chunk), ca.SX.sym("v_t", chunk), ca.SX.sym("active", chunk)
        step = _drive_step()
        x, xs, us, peak = x0, [], [], ca.SX(0.0)
        for k in range(chunk):
            x, u, peak = step(x, delta_t[k], v_t[k], active[k], peak, rig, law, period)
            xs.append(x)
            us.append(u)
        one = ca.Function("drive", [x0, delta_t, v_t, active, rig, law, period],
                          [ca.horzcat(*xs), ca.horzcat(*us), peak])
        steers, speed = ca.SX.sym("delta_t", width), ca.SX.sym("v_t")
        branches = [one(x0, ca.repmat(steers[j], chunk, 1), ca.repmat(speed, chunk, 1), ca.DM.ones(chunk), rig,
                        law, period) for j in range(width)]
        held = ca.Function("held", [x0, steers, speed, rig, law, period],
                           [ca.horzcat(*[ca.horzcat(x0, b[0]) for b in branches]),
                            ca.horzcat(*[b[1] for b in branches]), ca.horzcat(*[b[2] for b in branches])])
        lo, hi = primitive_steer_range(x0[2] - x0[3], rig_from(rig), m, law)
        # virtual_steer_set's numbers: np.linspace(hi, lo, width) as numpy computes it, its last value set to lo.
        own = ca.vertcat(*[j * ((lo - hi) / max(width - 1, 1)) + hi for j in range(width - 1)], lo) if width > 1 \
            else hi
        x_own, u_own, peak_own = held(x0, own, speed, rig, law, period)
        steered = ca.Function("steered", [x0, speed, rig, law, period], [x_own, u_own, peak_own, own.T, hi - lo])
        # The rig, its law and the period are shared by every branch of the map, not mapped.
        mapped = one.map("drive_map", "serial", width, [4, 5, 6], [])
        bound = (rig_values(p), reverse_law(p), dt)
        return DriveKernel(BufferedFunction(_compiled(code, "search_drive", mapped), bound=bound),
                           BufferedFunction(_compiled(code, "search_held", held), bound=bound),
                           BufferedFunction(_compiled(code, "search_steered", steered), bound=bound), width, chunk,
                           p.max_steer)

    def _call(self, x0: np.ndarray, delta_t: np.ndarray, v_t: np.ndarray, active: np.ndarray):
        """One call on ``W`` branches: ``x0[W, 4]``, the rest ``[W, C]`` -> ``(x[W, C, 4], u[W, C, 2], peak[W])``."""
        w, c = self.width, self.chunk
        # Column-major [4, W] is C-ordered [W, 4]: the arrays go in as they are.
        xs, us, peak = self.function(x0, delta_t, v_t, active)
        # Mapped outputs are the branches' blocks side by side: column j C + k is branch j, sample k.
        return xs.reshape(w, c, 4), us.reshape(w, c, 2), peak

    def primitives(self, x0: np.ndarray, delta_t: np.ndarray, speed: float) -> Rollout:
        """:func:`~stack.planning.primitives.reverse_rollout` of ``delta_t[W]`` from ``x0`` at trailer speed
        ``-speed`` over the kernel's chunk of samples, in one call."""
        w, c = self.width, self.chunk
        if len(delta_t) != w:
            raise ValueError(f"this kernel rolls out {w} primitives, not {len(delta_t)}")
        xs, us, peak = self.held(x0, delta_t, -speed)
        return Rollout(xs.reshape(w, c + 1, 4), us.reshape(w, c, 2), np.asarray(delta_t, dtype=float),
                       np.full(w, -1, dtype=np.int8), peak <= self.max_steer + STEER_TOLERANCE)

    def node_primitives(self, x0: np.ndarray, speed: float) -> Rollout | None:
        """:meth:`primitives` at the node's own virtual-steer set (:func:`~stack.planning.primitives.virtual_steer_set`
        of its hitch over the kernel's width) in one call; None where its hitch admits no virtual steer."""
        w, c = self.width, self.chunk
        xs, us, peak, delta_t, band = self.steered(x0, -speed)
        if band[0] < 0.0:
            return None
        return Rollout(xs.reshape(w, c + 1, 4), us.reshape(w, c, 2), delta_t, np.full(w, -1, dtype=np.int8),
                       peak <= self.max_steer + STEER_TOLERANCE)

    def schedule(self, x0: np.ndarray, delta_t: np.ndarray, v_t: np.ndarray,
                 active: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`~stack.planning.primitives.drive` of ``B <= W`` branches from ``x0`` with per-sample virtual
        steer ``delta_t[B, S]``, trailer speed ``v_t[B]`` (or per sample, ``[B, S]``) and ``active[B, S]`` (the
        rig stands where not):
        ``(x[B, S + 1, 4], u[B, S, 2], feasible[B])``."""
        b, s = delta_t.shape
        w, c = self.width, self.chunk
        if b > w:
            raise ValueError(f"this kernel drives at most {w} branches, not {b}")
        chunks = -(-s // c)
        # Zero-padded to the kernel's width and whole chunks (np.pad's generality cost more than the call).
        dt_, act, vt = np.zeros((w, chunks * c)), np.zeros((w, chunks * c)), np.zeros((w, chunks * c))
        dt_[:b, :s], act[:b, :s] = delta_t, active
        vt[:b, :s] = np.asarray(v_t, dtype=float).reshape(b, -1)
        xs, us, peak = np.empty((w, chunks * c + 1, 4)), np.empty((w, chunks * c, 2)), np.zeros(w)
        xs[:, 0] = x0
        for i in range(chunks):
            cut = slice(i * c, (i + 1) * c)
            x, u, pk = self._call(xs[:, i * c], dt_[:, cut], vt[:, cut], act[:, cut])
            xs[:, i * c + 1:(i + 1) * c + 1], us[:, cut] = x, u
            peak = np.maximum(peak, pk)
        return xs[:b, :s + 1], us[:b, :s], peak[:b] <= self.max_steer + STEER_TOLERANCE


@dataclass(frozen=True, slots=True)
class ForwardKernel:
    """:func:`~stack.planning.primitives.forward_rollout` in one CasADi call: ``count`` constant front steers from
    the left limit to the right over ``steps`` samples."""

    function: BufferedFunction
    """``(x0[4], speed) -> (x[4, W (S + 1)], u[2, W S])``, branch j's states in columns ``j (S + 1) ..
    j (S + 1) + S`` (``x0`` first), its inputs in ``j S .. j S + S - 1``."""
    steer: np.ndarray
    """``[W]`` the front steers [rad]."""
    steps: int
    """Samples per branch S."""

    @staticmethod
    def build(p: VehicleParams, dt: float, steps: int, count: int, code: CodeCache | None = None) -> "ForwardKernel":
        """The kernel of ``count`` forward primitives of ``steps`` samples of ``dt``, on generated C from ``code``
        when given."""
        m = casadi_math()
        x0, speed, rig, period = ca.SX.sym("x0", 4), ca.SX.sym("speed"), rig_symbol(), ca.SX.sym("dt")
        x, v, delta_f = ca.SX.sym("x", 4), ca.SX.sym("v"), ca.SX.sym("steer")
        step = ca.Function("hold_step", [x, v, delta_f, rig, period],  # see _drive_step
                           [hold_vector(x, v, delta_f, period, rig_from(rig), m)])
        limit = rig_from(rig).max_steer
        cols, inputs = [], []
        for j in range(count):
            # np.linspace(max_steer, -max_steer, count) as numpy computes it, its last value set to the end.
            delta = -limit if 0 < j == count - 1 else j * ((-limit - limit) / max(count - 1, 1)) + limit
            x = x0
            cols.append(x0)
            for _ in range(steps):
                x = step(x, speed, delta, rig, period)
                cols.append(x)
                inputs.append(ca.vertcat(speed, delta))
        f = ca.Function("forward", [x0, speed, rig, period], [ca.horzcat(*cols), ca.horzcat(*inputs)])
        return ForwardKernel(BufferedFunction(_compiled(code, "search_forward", f), bound=(rig_values(p), dt)),
                             np.linspace(p.max_steer, -p.max_steer, count), steps)

    def primitives(self, x0: np.ndarray, speed: float) -> Rollout:
        """The forward primitives from ``x0`` at rear speed ``speed`` (all realisable: the steer is at its limits
        or within)."""
        w, s = len(self.steer), self.steps
        x, u = self.function(x0, speed)
        return Rollout(x.reshape(w, s + 1, 4), u.reshape(w, s, 2), self.steer.copy(), np.ones(w, dtype=np.int8),
                       np.ones(w, dtype=bool))


def _compiled(code: CodeCache | None, name: str, f: ca.Function) -> ca.Function:
    """``f`` on its generated C, compiled once per machine into ``code`` (``f`` itself without one)."""
    return f if code is None else code.function(name, f)


@dataclass(slots=True)
class SearchKernels:
    """Drive kernels built on first use and kept for the next search (building one takes some 20 ms, about a
    search's worth of time on an easy start).

    With ``code``, each kernel runs on generated C compiled once per machine (a call took 22 us against 38 us
    interpreted, measured on a node's three reverse primitives); without, interpreted.
    """

    code: CodeCache | None = None
    """Where compiled kernels are kept (None: interpreted)."""
    _built: BoundedCache = field(default_factory=lambda: BoundedCache(16))

    def get(self, p: VehicleParams, dt: float, chunk: int, width: int) -> DriveKernel:
        """The kernel of ``width`` branches of ``chunk`` samples of ``dt`` for rig ``p``."""
        return self._built.get((p, dt, chunk, width), lambda: DriveKernel.build(p, dt, chunk, width, self.code))

    def forward(self, p: VehicleParams, dt: float, steps: int, count: int) -> ForwardKernel:
        """The forward-primitive kernel of ``count`` steers over ``steps`` samples of ``dt`` for rig ``p``."""
        return self._built.get(("forward", p, dt, steps, count),
                               lambda: ForwardKernel.build(p, dt, steps, count, self.code))

    def line(self, p: VehicleParams, dt: float, width: int) -> LineKernel:
        """The goal connection along the goal's line (:class:`~stack.planning.line_shot.LineKernel`) of ``width``
        look-aheads at sample period ``dt`` for rig ``p``."""
        return self._built.get(("line", p, dt, width), lambda: LineKernel.build(p, dt, width, code=self.code))
