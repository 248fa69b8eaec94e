"""NMPC tracker of a time-indexed reference: built once, then each step sets parameters, warm starts and solves.

The plant's steering angle is not measured (the measured state is the 4-vector of the model), so the
tracker carries the actuator angle as a state of its own problem and assumes the last command it sent is
the angle in force when the next period starts (the rig model ramps the actuator to its command within a
period); before the first command it assumes ``initial_steer`` (default: the plan's actuator angle at
its start). With ``cfg.estimate_bias`` a :class:`ModelErrorObserver` estimates a constant steering bias
(and the speed scale error) and the prediction model adds the bias to the wheel angle.

After ``cfg.max_consecutive_failures`` failed solves in a row the tracker gives up: it commands a stop and
says so in its diagnostics (``abort``), and the loop ends the run with outcome ``controller_failure``; until
then a failed solve applies the shifted previous solution.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np

from stack.control.cusp_gate import CuspGate
from stack.control.observer import ModelErrorObserver
from stack.core.records import GeometryEstimate
from stack.control.ocp import TrackingOcp, build_tracking_ocp
from stack.control.moving_kernel import nearest_joined_into
from stack.control.prediction import FAR, MovingPrediction, gaps_to_moving, slots_for
from stack.control.solvers import Backend, make_backend
from stack.core.config import ControllerConfig
from stack.core.kinematics import trailer_axle
from stack.core.moving import MovingObstacle
from stack.core.obstacle_index import ObstacleIndex
from stack.core.records import ControlOutput, Diagnostics
from stack.core.reference import Reference
from stack.core.vehicle import VehicleParams
from stack.optim.blocks import rig_values, stage_model
from stack.optim.buffered import BufferedFunction
from stack.optim.compiled import CodeCache
from stack.optim.exact_clearance import ExactTerms, StageTerms, TermCounts

TWO_PI = 2.0 * np.pi
LOOKAHEAD_STEP_S = 0.5
"""[s] How finely the moving-obstacle check samples its look-ahead beyond the horizon."""
RIG_ROWS_TOLERANCE = 0.002
"""[m] The plan's clearance rows, found once per reference state, are found again once the estimated lengths have
moved this much since."""
WAIT_LATER_S = 1.0
"""[s] A tracker that sees a moving obstacle coming drives on while the reference this much later would still be a
clear place to wait (a margin for the rig's lag behind its reference)."""


def align_yaws(x: np.ndarray, like: np.ndarray) -> np.ndarray:
    """``x`` with its yaw angles moved by whole turns to the branch nearest to ``like``'s (references are unwrapped)."""
    out = np.array(x, dtype=float)
    out[2:4] += TWO_PI * np.round((like[2:4] - out[2:4]) / TWO_PI)
    return out


@dataclass(frozen=True, eq=False)
class TrackerProblem:
    """The built NMPC problem and its solver: depends on the vehicle and controller config, not on the run.

    Building it (CasADi code generation for the problem, its derivatives and the solver) costs far more than
    a run's first solve, so a caller running many scenarios with the same rig and config (a sweep worker)
    builds it once with :func:`build_tracker_problem` and hands it to every :class:`NmpcTracker`. The map
    enters each solve as parameters. Its backend evaluates through buffers of its own, so trackers sharing a
    problem must step one at a time (one problem per thread, as the sweep's per-thread cache keeps them).
    """

    vehicle: VehicleParams
    """The rig the tracker believes in."""
    cfg: ControllerConfig
    """Every tunable of the tracker."""
    counts: TermCounts | None
    """The exact clearance terms per body of the clearance rows; None when the problem has none."""
    ocp: TrackingOcp
    """The discretised problem."""
    backend: Backend
    """Its solver."""
    step_model: ca.Function
    """One control period of the rig model, ``(x, steer, v, steer_cmd, bias, gain, rig, lengths) -> x+``."""
    moving_slots: int = 0
    """How many predicted moving-obstacle discs the clearance rows keep clear of."""


def build_tracker_problem(vehicle: VehicleParams, cfg: ControllerConfig, *, clearance: bool | None = None,
                          code: CodeCache | None = None, moving_slots: int = 0) -> TrackerProblem:
    """Discretise the tracking problem and build its solver.

    ``clearance`` (default ``cfg.clearance``) False drops the clearance rows. ``code`` is
    where the compiled solver is kept with ``cfg.compiled`` (default the user's cache). ``moving_slots`` is the
    number of moving-obstacle discs per body (:func:`stack.control.prediction.slots_for`) each row avoids.
    """
    use_clearance = cfg.clearance if clearance is None else clearance
    counts = TermCounts(points=cfg.clearance_points) if use_clearance else None
    ocp = build_tracking_ocp(vehicle, cfg, counts, moving_slots=moving_slots if use_clearance else 0)
    code = (code or CodeCache.default()) if cfg.compiled else None
    return TrackerProblem(vehicle, cfg, counts, ocp, make_backend(cfg, ocp, code),
                          stage_model(cfg.dt, cfg.substeps, geometry=True),
                          moving_slots if use_clearance else 0)


class NmpcTracker:
    """Multiple-shooting NMPC on the rig model, IPOPT by default; see the module docstring for the steer state."""

    def __init__(self, reference: Reference, vehicle: VehicleParams, cfg: ControllerConfig = ControllerConfig(),
                 obstacles: ObstacleIndex | None = None, *, problem: TrackerProblem | None = None,
                 initial_steer: float | None = None, clock: Callable[[], float] = time.perf_counter,
                 code: CodeCache | None = None, moving: tuple[MovingObstacle, ...] = ()) -> None:
        """Build the problem and the solver (compiled through ``code`` with ``cfg.compiled``), or take ``problem``
        built for this vehicle and config (``code`` then plays no part).

        Clearance rows are on when ``cfg.clearance`` is and the map's ``obstacles`` are given.
        ``moving``: obstacles the rows keep ``cfg.moving_clearance`` from, predicted as ``cfg.moving_prediction``
        says; while the reference ahead would come closer than that to them, the reference waits (see
        :meth:`step`). They need the clearance rows.
        The observer's lengths (from ``cfg.observer``'s prior on) are parameters of the problem: a calibration or a
        new estimate reuses the problem built for ``vehicle``.
        """
        use_clearance = cfg.clearance and obstacles is not None
        if moving and not use_clearance:
            raise ValueError("moving obstacles need the clearance rows (controller.clearance and the map's obstacles)")
        prediction = MovingPrediction(moving, cfg.moving_prediction, cfg.moving_clearance, cfg.dt) if moving else None
        slots = slots_for(moving)
        if problem is None:
            problem = build_tracker_problem(vehicle, cfg, clearance=use_clearance, code=code, moving_slots=slots)
        elif problem.vehicle != vehicle or problem.cfg != cfg or (problem.counts is not None) != use_clearance \
                or problem.moving_slots != slots:
            raise ValueError("the tracker problem was built for another vehicle, config, clearance setting or "
                             "number of moving-obstacle discs")
        self._prediction = prediction
        self._reference = reference
        self._gate = CuspGate(reference, cfg.cusp)
        self._vehicle = vehicle
        self._cfg = cfg
        self._clock = clock
        self._problem_slots = problem.moving_slots
        self._ocp = problem.ocp
        self._backend = problem.backend
        # The tracker's own buffer (the problem may be shared): a plain call's DM conversions cost more than
        # the model (measured 140 us per call in a profile, a few us through the buffer).
        self._step_model = BufferedFunction(problem.step_model)
        self._terms = ExactTerms(obstacles, vehicle, problem.counts, cfg.clearance_sharpness) \
            if problem.counts is not None else None
        self._observer = ModelErrorObserver(vehicle, cfg.observer, cfg.substeps) if cfg.estimate_bias else None
        self._rig = vehicle
        """The rig as the tracker believes it now: ``vehicle`` with the observer's lengths."""
        self._rig_vector = rig_values(vehicle)
        """``vehicle`` as the problem's rig parameter (its lengths are the ``lengths`` parameter's)."""
        self._rig_of_rows = vehicle
        """The rig the remembered plan rows were found for."""
        if initial_steer is None:
            initial_steer = reference.initial_steer
        self._steer = float(np.clip(initial_steer, -vehicle.max_steer, vehicle.max_steer))
        self._w: np.ndarray | None = None
        self._lam_x = np.zeros(self._ocp.layout.n_w)
        self._lam_g = np.zeros(self._ocp.layout.n_g)
        self._t_prev: float | None = None
        self._y_prev: np.ndarray | None = None
        self._u_prev: np.ndarray | None = None
        self._steer_prev = self._steer
        self._failures = 0
        self._failures_in_row = 0
        self._shift_maps: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._plan_clearance: dict[bytes, np.ndarray] = {}
        self._p_slices = {b.name: b.slice for b in self._ocp.params.blocks}
        self._fix: tuple[float, np.ndarray] | None = None
        self._update_rig()

    @property
    def failures(self) -> int:
        """Solves that failed so far (each applied the shifted previous solution instead)."""
        return self._failures

    @property
    def bias_estimate(self) -> float:
        """The steering-bias estimate in use [rad] (0 without ``estimate_bias``)."""
        return self._observer.bias if self._observer else 0.0

    @property
    def speed_gain_estimate(self) -> float:
        """The delivered-per-commanded speed in use (1 without ``estimate_bias``)."""
        return self._observer.speed_gain if self._observer else 1.0

    @property
    def geometry(self) -> GeometryEstimate | None:
        """The observer's estimate of the lengths and the hitch sensor (None without an observer)."""
        return self._observer.geometry() if self._observer else None

    @property
    def rig(self) -> VehicleParams:
        """The rig the tracker predicts with now: the vehicle it was built for, with the estimated lengths."""
        return self._rig

    def _update_rig(self) -> None:
        """Take the observer's current lengths into the numeric models (the problem takes them as parameters)."""
        if self._observer is None:
            return
        self._rig = self._observer.geometry().vehicle(self._vehicle)
        if self._terms is not None:
            self._terms = dataclasses.replace(self._terms, vehicle=self._rig)
        moved = abs(self._rig.hitch_offset - self._rig_of_rows.hitch_offset) + \
            abs(self._rig.trailer_wheelbase - self._rig_of_rows.trailer_wheelbase)
        if moved > RIG_ROWS_TOLERANCE:
            self._plan_clearance.clear()
            self._rig_of_rows = self._rig

    def _lengths(self) -> np.ndarray:
        """The lengths the problem predicts with now: (hitch offset, trailer wheelbase) [m]."""
        return np.array([self._rig.hitch_offset, self._rig.trailer_wheelbase])

    def _axle_uncertainty(self) -> float | None:
        """How far the true trailer axle may lie from the one the vehicle's lengths put it at [m]: the estimate's
        shift of the straight rig's axle distance plus two of its standard deviations (None without estimates)."""
        g = self.geometry
        if g is None or not self._cfg.observer.estimate_geometry:
            return None
        v = self._vehicle
        return abs(g.hitch_offset + g.trailer_wheelbase - v.hitch_offset - v.trailer_wheelbase) + 2.0 * g.axle_std

    def step(self, t: float, measured: np.ndarray) -> ControlOutput:
        """Solve for the command to apply from ``t``; on failure apply the shifted previous solution.

        ``measured`` is the raw measurement (the hitch sensor's bias in its trailer yaw); the observer takes the
        estimated bias out before the tracker uses it."""
        raw = np.asarray(measured, dtype=float).reshape(4)
        valid = bool(np.isfinite(raw).all())
        y = self._observer.corrected(raw) if valid and self._observer is not None else raw
        if valid:
            tau, until = self._gate.advance(t, trailer_axle(y, self._rig),
                                            0.0 if self._u_prev is None else float(self._u_prev[0]))
        else:
            tau, until = self._gate.advance(t, np.full(2, np.inf), 0.0)
        x_ref, u_ref = self._reference.window(tau, self._cfg.horizon, self._cfg.dt, until)
        if self._prediction is not None:
            x_ref, u_ref, yielding, moving = self._yield(t, tau, until, x_ref, u_ref)
        else:
            yielding, moving = False, None
        if valid:
            raw = align_yaws(raw, x_ref[0])
            self._observe(t, raw)
            y = self._observer.corrected(raw) if self._observer is not None else raw
            self._update_rig()
        w0, lam_x0, lam_g0 = self._warm_start(t, y if valid else None, x_ref, u_ref)
        t0 = self._clock()
        if valid:
            res = self._solve(w0, lam_x0, lam_g0, y, x_ref, u_ref, moving)
            ok = res.success and bool(np.isfinite(res.w).all())
            iterations, status = res.iterations, ("ok" if ok else res.status)
        else:
            ok, iterations, status = False, 0, "invalid_measurement"
        solve_ms = 1e3 * (self._clock() - t0)
        if ok:
            self._w = res.w
            self._lam_x = np.where(np.isfinite(res.lam_x), res.lam_x, 0.0)
            self._lam_g = np.where(np.isfinite(res.lam_g), res.lam_g, 0.0)
            self._failures_in_row = 0
        else:
            self._failures += 1
            self._failures_in_row += 1
            self._w, self._lam_x, self._lam_g = w0, lam_x0, lam_g0
        abort = self._failures_in_row >= self._cfg.max_consecutive_failures
        u = np.array([0.0, self._steer]) if abort else self._command(self._w)
        if abort:
            status = f"gave up after {self._failures_in_row} failed solves in a row ({status})"
        self._remember(t, raw if valid else None, u)
        lay = self._ocp.layout
        slack = float(self._w[lay.s].max()) if lay.s.size else 0.0
        diag = Diagnostics(solve_ms=solve_ms, iterations=int(iterations), status=status, failed=not ok,
                           predicted=self._w[lay.z[:, :4]].copy(), reference=np.array(x_ref),
                           bias_estimate=self.bias_estimate, abort=abort, clearance_slack=slack, yielding=yielding,
                           geometry=self.geometry, geometry_uncertainty=self._axle_uncertainty())
        return ControlOutput(u, diag)

    def _yield(self, t: float, tau: float, until: float, x_ref: np.ndarray, u_ref: np.ndarray):
        """``(x_ref, u_ref, yielding, discs)``: the window to track, whether it waits for a moving obstacle, and
        the obstacles' predicted discs at its stages 1..N (``[N, S, 3]``, for the clearance rows).

        It waits (holds still at the reference now, and the reference clock waits with it) when the reference
        driven on over ``cfg.moving_lookahead`` would come closer than ``cfg.moving_clearance`` to a predicted
        obstacle, and holding still keeps further from them, and no place a little further on
        (:data:`WAIT_LATER_S`) would be clear to wait at. The check is in space and time: a crossing the rig
        reaches after the obstacle has gone does not block, and an obstacle that would walk into the rig where it
        stands does not make it stop there. It looks further ahead than the horizon because where the rig may
        wait is decided early: a trailer already across a walkway is in the way whether it stops or not. Beyond
        the horizon it samples every :data:`LOOKAHEAD_STEP_S`, where the bodies and the obstacles' reach are
        larger than what either moves between two samples.
        """
        cfg = self._cfg
        beyond = np.arange(cfg.horizon * cfg.dt + LOOKAHEAD_STEP_S, cfg.moving_lookahead + 1e-9, LOOKAHEAD_STEP_S)
        offsets = np.concatenate((cfg.dt * np.arange(cfg.horizon + 1), beyond))
        discs = self._prediction.discs(t, t + offsets)
        horizon = discs[1:cfg.horizon + 1]
        ahead = x_ref if not beyond.size else np.concatenate(
            (x_ref, self._reference.state_at(np.minimum(tau + beyond, until))))
        on = float(gaps_to_moving(ahead, discs, self._rig).min())
        if on >= 0.0:
            return x_ref, u_ref, False, horizon
        # Not yet while the rig could still wait clear of them a little further on: it waits at the last place
        # that is clear, not wherever it first sees the conflict coming.
        later = self._reference.state_at(min(tau + WAIT_LATER_S, until))
        if float(gaps_to_moving(np.broadcast_to(later, ahead.shape), discs, self._rig).min()) >= 0.0:
            return x_ref, u_ref, False, horizon
        x_stay, u_stay = self._reference.window(tau, cfg.horizon, cfg.dt, tau)
        if float(gaps_to_moving(np.broadcast_to(x_stay[:1], ahead.shape), discs, self._rig).min()) <= on:
            return x_ref, u_ref, False, horizon
        self._gate.delay(cfg.dt)
        return x_stay, u_stay, True, horizon

    def retarget(self, reference: Reference) -> None:
        """Track ``reference`` from the next step on (a replan); the estimates and the actuator state carry over.

        The next solve starts from a rollout of the new reference, as the first one did.
        """
        self._reference = reference
        self._gate = CuspGate(reference, self._cfg.cusp)
        self._plan_clearance.clear()
        self._w = None
        self._lam_x = np.zeros(self._ocp.layout.n_w)
        self._lam_g = np.zeros(self._ocp.layout.n_g)

    def observe_trailer(self, t: float, fix: np.ndarray) -> None:
        """A trailer GNSS fix ``(x_t, y_t, psi2)`` taken at ``t``: the observer folds it in with that tick's
        measurement (without an observer it is not used)."""
        self._fix = (t, np.asarray(fix, dtype=float))

    def _observe(self, t: float, y: np.ndarray) -> None:
        """Feed the observer the last tick: the previous measurement, the actuator then, the command, and ``y``.

        Only a tick this tracker commanded: after a gap (the safety layer stopped the rig meanwhile, with commands
        of its own) the previous command says nothing of what happened."""
        if t - (self._t_prev if self._t_prev is not None else -np.inf) > 1.5 * self._cfg.dt:
            return
        if self._observer and self._y_prev is not None and self._t_prev is not None:
            self._observer.update(align_yaws(self._y_prev, y), self._steer_prev, self._u_prev, y, t - self._t_prev)
            if self._fix is not None and abs(self._fix[0] - t) < 1e-9:
                self._observer.trailer_fix(self._fix[1])
        self._fix = None

    def _remember(self, t: float, y: np.ndarray | None, u: np.ndarray) -> None:
        """What the next step needs of this one: time, measurement, the actuator angle now and the command."""
        self._t_prev = t
        self._y_prev = y
        self._u_prev = u
        self._steer_prev = self._steer
        self._steer = float(u[1])

    def _warm_start(self, t: float, y: np.ndarray | None, x_ref: np.ndarray, u_ref: np.ndarray):
        """The primal-dual guess: a rollout of the plan at the first step, then the shifted previous solution."""
        lay = self._ocp.layout
        if self._w is None:
            w0 = self._guess_from_reference(y if y is not None else x_ref[0], u_ref)
            lam_x0, lam_g0 = self._lam_x, self._lam_g
        else:
            w0, lam_x0, lam_g0 = self._shifted(t)
        w0[lay.z[0]] = np.concatenate((y if y is not None else w0[lay.z[0, :4]], [self._steer]))
        return w0, lam_x0, lam_g0

    def _solve(self, w0, lam_x0, lam_g0, y: np.ndarray, x_ref: np.ndarray, u_ref: np.ndarray,
               moving: np.ndarray | None):
        """Fill the parameters (the clearance terms at the guess, the moving obstacles' predicted discs ``moving[N, S,
        3]`` at stages 1..N), lift the slacks, and solve."""
        sl = self._p_slices
        p = np.zeros(self._ocp.params.size)
        p[sl["x0"]] = y
        p[sl["steer0"]] = self._steer
        p[sl["bias"]] = self.bias_estimate
        p[sl["gain"]] = self.speed_gain_estimate
        p[sl["rig"]] = self._rig_vector
        p[sl["dt"]] = self._cfg.dt
        p[sl["lengths"]] = self._lengths()
        p[sl["plan_lengths"]] = self._reference.lengths
        p[sl["x_ref"]] = np.ravel(x_ref)
        p[sl["u_ref"]] = np.ravel(u_ref)
        if self._terms is not None:
            terms, relax, rows = self._clearance_terms(w0, x_ref)
            p[sl["corners"]] = terms.corners.ravel()
            p[sl["points"]] = terms.points.ravel()
            p[sl["shift"]] = terms.least.ravel()
            p[sl["relax"]] = relax.ravel()
            if moving is not None:
                rows = self._join_moving(p, moving, w0, rows)
            # Slacks where the rows at the guess need them: an interior-point start with slacks at their bound
            # where the rows are violated is the worst case for IPOPT; where the rows hold they cost nothing.
            # The rows are the terms' values at the guess, exact there: no evaluation of g is needed (the
            # last stage's rows are on the model's next state, which equals the guess's last state: every warm
            # start rolls its tail out through the model).
            w0[self._ocp.layout.s] = np.maximum(-rows, 0.0)
        return self._backend.solve(w0, lam_x0, lam_g0, p)

    def _join_moving(self, p: np.ndarray, discs: np.ndarray, w: np.ndarray, static: np.ndarray) -> np.ndarray:
        """Fill the moving obstacles' parameters of stages 1..N (their discs ``[N, S, 3]``) and return the joined
        rows' values at the guess ``w`` (``static[N, 2]``: the static terms there), as
        :func:`stack.control.ocp._moving_function` forms them."""
        states = w[self._ocp.layout.z[1:, :4]]
        gaps = gaps_to_moving(states, discs, self._rig)
        kept, rows = np.empty((len(states), 2, self._problem_slots, 3)), np.empty((len(states), 2))
        nearest_joined_into(gaps, np.ascontiguousarray(discs), np.ascontiguousarray(static),
                            self._cfg.clearance_sharpness, FAR, kept, rows)
        p[self._p_slices["moving"]] = kept.ravel()  # [N, 2, K, 3]: each body's nearest discs
        return rows

    def _command(self, w: np.ndarray) -> np.ndarray:
        """(v, steer) of the first stage, clipped to the actuator limits; finite whatever ``w`` holds."""
        lay, veh = self._ocp.layout, self._vehicle
        v, delta = float(w[lay.u[0, 0]]), float(w[lay.z[1, 4]])
        if not np.isfinite(v):
            v = 0.0
        if not np.isfinite(delta):
            delta = self._steer
        step = veh.max_steer_rate * self._cfg.dt
        delta = float(np.clip(delta, self._steer - step, self._steer + step))
        return np.array([np.clip(v, -veh.max_speed, veh.max_speed), np.clip(delta, -veh.max_steer, veh.max_steer)])

    def _guess_from_reference(self, x_start: np.ndarray, u_ref: np.ndarray) -> np.ndarray:
        """The first solve's warm start: the planned inputs over the window, rolled out from ``x_start``.

        A rollout rather than the planned states themselves: with the start off the plan, the planned states
        leave a gap at the first stage that IPOPT has to close while the clearance rows, satisfied at the
        plan, turn violated on the way, and from slacks sitting at their bound that cost it its iteration cap
        (measured). The rollout is consistent from the start, and the slacks are then set to match.
        """
        lay, veh, dt = self._ocp.layout, self._vehicle, self._cfg.dt
        bias, gain = self.bias_estimate, self.speed_gain_estimate
        w = np.zeros(lay.n_w)
        steer = np.concatenate(([self._steer], np.clip(u_ref[:, 1] - bias, -veh.max_steer, veh.max_steer)))
        rate = np.clip(np.diff(steer) / dt, -veh.max_steer_rate, veh.max_steer_rate)
        steer = self._steer + dt * np.concatenate(([0.0], np.cumsum(rate)))
        v = np.clip(u_ref[:, 0], -veh.max_speed, veh.max_speed)
        w[lay.u] = np.column_stack((v, rate))
        x = np.array(x_start, dtype=float)
        w[lay.z[0]] = np.concatenate((x, [steer[0]]))
        for k in range(self._cfg.horizon):
            x = self._step_model(x, steer[k], v[k], steer[k + 1], bias, gain, self._rig_vector,
                                 self._lengths())[0]
            w[lay.z[k + 1]] = np.concatenate((x, [steer[k + 1]]))
        return w

    def _clearance_terms(self, w: np.ndarray, x_ref: np.ndarray) -> tuple[StageTerms, np.ndarray, np.ndarray]:
        """Per stage 1..N: the exact clearance terms at the guess ``w``, the relaxations and the clearance rows'
        values at ``w`` without slack ``[N, 2]`` (the terms are exact at ``w``).

        The relaxation is how far the plan's own clearance beyond the margin (at the reference window) falls short
        of ``cfg.clearance_tolerance``: the tracker keeps the margin where the plan keeps the margin plus the
        tolerance and, elsewhere, comes at most ``clearance_tolerance`` closer than the plan (without it the
        tracker would leave the plan in every tight spot to buy clearance the plan never had).
        """
        cfg = self._cfg
        here = self._terms.at(w[self._ocp.layout.z[1:, :4]])
        plan = self._plan_rows(x_ref[1:]) - cfg.clearance_margin
        relax = np.maximum(cfg.clearance_tolerance - plan, 0.0)
        return here, relax, here.rows - cfg.clearance_margin + relax

    def _plan_rows(self, states: np.ndarray) -> np.ndarray:
        """``[N, 2]`` the clearance rows of the plan's own states ``states[N, 4]``, each found once per reference:
        from one period to the next the window moves on by a stage, so all but its newest states were seen (and
        finding the terms of every state again was a fifth of a real-time iteration, measured)."""
        memo = self._plan_clearance
        if len(memo) > 8 * self._cfg.horizon:  # a bound: the states of the last few windows are what repeats
            memo.clear()
        # Rounded to the nanometre: the window's times are sums of periods, whose last bits drift from one period
        # to the next, and unrounded states missed two keys in five (measured).
        states = np.round(states, 9)
        keys = [row.tobytes() for row in states]
        new = [i for i, k in enumerate(keys) if k not in memo]
        if new:
            for i, rows in zip(new, self._terms.at(states[new]).rows):
                memo[keys[i]] = rows
        return np.array([memo[k] for k in keys])

    def _shift_map(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Index maps moving every stage block ``k`` stages earlier (the tail repeats the last stage)."""
        if k not in self._shift_maps:
            lay = self._ocp.layout
            n = self._cfg.horizon
            mw, mg = np.arange(lay.n_w), np.arange(lay.n_g)
            z_src = np.minimum(np.arange(n + 1) + k, n)
            u_src = np.minimum(np.arange(n) + k, n - 1)
            mw[lay.z] = lay.z[z_src]
            mw[lay.u] = lay.u[u_src]
            if lay.s.size:
                mw[lay.s] = lay.s[u_src]
            mg[lay.g_dyn] = lay.g_dyn[z_src]
            mg[lay.g_path] = lay.g_path[u_src]
            self._shift_maps[k] = (mw, mg)
        return self._shift_maps[k]

    def _shifted(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The previous primal-dual solution moved to time ``t``, the tail extended by the model."""
        lay, n = self._ocp.layout, self._cfg.horizon
        k = int(np.clip(round((t - self._t_prev) / self._cfg.dt), 0, n))
        mw, mg = self._shift_map(k)
        w, lam_x, lam_g = self._w[mw], self._lam_x[mw], self._lam_g[mg]
        if k > 0:
            # Hold the last input with zero steer rate and roll the model forward, so the tail is dynamically
            # consistent instead of a standing copy of the last state.
            bias, gain = self.bias_estimate, self.speed_gain_estimate
            for j in range(n - k, n):
                z, u = w[lay.z[j]], w[lay.u[j]]
                u[1] = 0.0
                w[lay.u[j]] = u
                x_next = self._step_model(z[:4], z[4], u[0], z[4], bias, gain, self._rig_vector,
                                                 self._lengths())[0]
                w[lay.z[j + 1]] = np.concatenate((x_next, [z[4]]))
        return w, lam_x, lam_g

