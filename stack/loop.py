"""The closed loop: the only place where planning, control, sim and sinks meet.

Each tick: measure -> (replan?) -> controller.step -> safety layer -> disturb -> plant.step -> StepRecord -> every
sink. While the safety layer stops the rig, it commands instead of the controller; once the rig stands, the loop
replans from there, and a run that cannot go on ends ``stopped_safe``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable, Iterable

import numpy as np

from stack.core.config import Goal, ReplanConfig, SimConfig
from stack.core.goal import in_goal
from stack.core.plan import Plan
from stack.core.records import (GEOMETRY_COLUMNS, Controller, Diagnostics, Retargetable, RunResult, Sink, StepRecord,
                                TrailerObserving)
from stack.core.kinematics import trailer_axle
from stack.core.reference import Reference, next_leg, tracking_errors
from stack.core.vehicle import VehicleParams
from stack.safety import SafetyLayer
from stack.sim.disturbances import Realisation
from stack.sim.plant import Plant, PlantState


@dataclass(frozen=True, slots=True)
class LoopSetup:
    """Everything a run needs besides its controller; shared by both runs of a scenario."""

    reference: Reference
    """The planned path in time."""
    plant: Plant
    """The simulated rig."""
    realisation: Realisation
    """The disturbances both runs meet."""
    goal: Goal
    """Where the trailer must end."""
    sim: SimConfig
    """Stop rules."""
    cusp_wait: float = 0.0
    """How long a tracker may wait at each of the plan's cusps [s] (``controller.cusp.max_wait``): its reference
    then runs late by up to that much per cusp."""

    def max_ticks(self, reference: Reference, waited: float = 0.0) -> int:
        """Ticks until the time limit: the reference's end plus the settle time, the waits at its cusps and the
        time ``waited`` for moving obstacles so far, capped."""
        horizon = min(reference.duration + self.sim.settle_time + len(reference.cusps) * self.cusp_wait + waited,
                      self.sim.time_limit)
        return min(int(np.ceil(horizon / self.plant.period)) + 1, self.realisation.ticks)


@dataclass(frozen=True, slots=True)
class Replanning:
    """How a run plans again: when (``cfg``) and how (``plan_from``, the planner from a measured state)."""

    cfg: ReplanConfig
    """Triggers and budget."""
    plan_from: Callable[..., Plan | str | None]
    """``plan_from(measured, avoid, vehicle)``: a new plan starting at the measured state ``[4]`` (its times from 0)
    for the rig ``vehicle`` (VehicleParams) around the extra standing polygons ``avoid`` (``[n, 2]`` each; the moving
    obstacles' footprints when waiting for them took too long), or why there is none (a sentence, or None)."""
    believed: object
    """stack.core.vehicle.VehicleParams the controller's references use."""
    plan_after_stop: Callable[..., Plan | str | None] | None = None
    """``plan_after_stop(measured, vehicle)``: the planner from where the safety layer stopped the rig (None:
    ``plan_from`` with no extra polygons)."""


class _ReplanState:
    """The replanning bookkeeping of one run: the triggers' memory and the budget spent."""

    def __init__(self, replanning: Replanning | None):
        self.replanning = replanning
        self.vehicle = replanning.believed if replanning is not None else None
        """The rig the reference was planned for: the believed one, then the estimate a replan was made for."""
        self.estimate = self.vehicle
        """The rig as the controller estimates it now (the believed one without an estimate)."""
        self.slack_ticks = 0
        self.last = -np.inf
        self.attempts = 0
        self.times: list[float] = []
        """When a new plan was adopted."""
        self.waited = 0.0
        """How long the tracker has been waiting for moving obstacles without a break [s]."""
        self.stop_replans = 0
        """Replans after safety stops so far."""

    def due(self, t: float, reference: Reference, leg: int, measured: np.ndarray, last: Diagnostics | None,
            dt: float) -> str | None:
        """Why to replan now, or None: 'drift' (too far from the plan), 'clearance' (the tracker kept missing its
        clearance margin), 'moving' (it has waited too long for moving obstacles) or 'estimate' (the geometry
        estimate has moved the plan's trailer ahead by more than ``max_estimate_shift``)."""
        r = self.replanning
        if r is None or not r.cfg.enabled or not np.all(np.isfinite(measured)):
            return None
        cfg = r.cfg
        if last is not None and last.geometry is not None:
            self.estimate = last.geometry.vehicle(r.believed)
        self.slack_ticks = self.slack_ticks + 1 if last is not None and last.clearance_slack > cfg.max_clearance_slack \
            else 0
        self.waited = self.waited + dt if last is not None and last.yielding else 0.0
        if self.attempts >= cfg.max_replans or t - self.last < cfg.min_interval:
            return None
        if self.waited >= cfg.moving_max_wait - 1e-9:  # a sum of periods, in floating point
            return "moving"
        if t >= reference.duration:
            return None
        e_ct, e_yaw = tracking_errors(reference, measured, self.vehicle, np.array([leg]))
        if abs(e_ct[0]) > cfg.max_cross_track or abs(e_yaw[0]) > cfg.max_yaw_error:
            return "drift"
        if self.slack_ticks >= cfg.slack_ticks:
            return "clearance"
        if cfg.max_estimate_shift > 0.0 and estimate_shift(reference, t, self.vehicle, self.estimate) > \
                cfg.max_estimate_shift:
            return "estimate"
        return None

    def attempt(self, t: float, measured: np.ndarray, avoid: tuple = ()) -> Plan | None:
        """Plan from ``measured`` around the standing polygons ``avoid``; counts against the budget whether or not
        a plan comes back."""
        self.attempts += 1
        self.last = t
        self.slack_ticks = 0
        self.waited = 0.0
        plan = self.replanning.plan_from(measured, avoid, self.estimate)
        if not isinstance(plan, Plan):
            return None
        self.times.append(t)
        self.vehicle = self.estimate
        return plan

    def after_stop(self, t: float, measured: np.ndarray, budget: int) -> Plan | str:
        """A plan from where the safety layer stopped the rig, or why there is none; ``budget`` such replans per run
        (apart from the triggers' budget)."""
        r = self.replanning
        if r is None or not r.cfg.enabled:
            return "this run does not replan (controller.replan.enabled, or a controller that cannot retarget)"
        if self.stop_replans >= budget:
            return f"its {budget} replan{'s' if budget != 1 else ''} after stops (safety.max_replans) are spent"
        self.stop_replans += 1
        self.last, self.slack_ticks, self.waited = t, 0, 0.0
        plan = r.plan_after_stop(measured, self.estimate) if r.plan_after_stop is not None \
            else r.plan_from(measured, (), self.estimate)
        if not isinstance(plan, Plan):
            return f"no plan from where it stands ({plan or 'the planner found none'})"
        self.times.append(t)
        self.vehicle = self.estimate
        return plan


def estimate_shift(reference: Reference, t: float, planned: VehicleParams, estimate: VehicleParams) -> float:
    """How far the trailer axle of the reference from ``t`` on lies from where the plan meant it [m]: the reference's
    car states with the ``estimate``'s lengths against the same states with the ``planned`` rig's (the largest)."""
    if estimate is planned or (estimate.hitch_offset == planned.hitch_offset
                               and estimate.trailer_wheelbase == planned.trailer_wheelbase):
        return 0.0
    ahead = reference.x[np.searchsorted(reference.t, t):]
    if len(ahead) == 0:
        return 0.0
    return float(np.max(np.hypot(*(trailer_axle(ahead, estimate) - trailer_axle(ahead, planned)).T)))


def _unbiased(measured: np.ndarray, hitch_bias: float) -> np.ndarray:
    """The measurement with the observer's latest estimate of the hitch sensor's bias taken out (as the tracker
    takes it out), for the safety layer, which watches the rig beside the tracker."""
    out = np.array(measured, dtype=float)
    out[3] += hitch_bias
    return out


def _pushed(state: PlantState, real: Realisation, k: int) -> PlantState:
    """The state after the one-off push, if it lands on tick ``k``."""
    if k != real.push_tick:
        return state
    x = state.x.copy()
    x[0:2] += real.push[0:2]
    x[3] += real.push[2]
    return PlantState(x, state.steer)


def _checked(u, diag: Diagnostics, last_u: np.ndarray) -> tuple[np.ndarray, Diagnostics]:
    """The command as sent: never NaN to the plant (stop where we are and say so)."""
    u = np.asarray(u, dtype=float)
    if u.shape != (2,) or not np.all(np.isfinite(u)):
        return np.array([0.0, last_u[1]]), dataclasses.replace(diag, status="non-finite command replaced",
                                                               failed=True)
    return u, diag


def _end(setup: LoopSetup, reference: Reference, state: PlantState, clearance: float, moving: np.ndarray, t: float,
         u: np.ndarray, diag: Diagnostics) -> str | None:
    """Why the run ends at this tick (the state's exact ``clearance`` and its distances to the moving obstacles
    given), or None."""
    event = setup.plant.event(state, clearance, moving) or ("controller_failure" if diag.abort else None)
    if event is not None:
        return event
    # At a standstill or creeping: a tracker holding the last reference point answers measurement noise with
    # centimetre-per-second corrections and would never command exactly zero.
    if t >= reference.duration - 1e-9 and in_goal(state.x, setup.goal, setup.plant.params) \
            and abs(u[0]) <= setup.sim.stop_speed:
        return "goal"
    return None


def _after_stop(safety: SafetyLayer, replans: _ReplanState, t: float, measured: np.ndarray, x_true: np.ndarray,
                goal: Goal, rig: VehicleParams) -> tuple[Plan | None, str | None, str]:
    """What follows a safety stop once the rig stands: ``(plan, None, '')`` to drive on, or ``(None, outcome,
    why)`` to end the run."""
    last = safety.stops[-1]
    if bool(in_goal(measured, goal, safety.vehicle)):
        # Stopped inside the goal region as measured: the manoeuvre is over, whatever the plan had left. The
        # referee (the true state of the ``rig``) says whether it truly is.
        if bool(in_goal(x_true, goal, rig)):
            return None, "goal", ""
        return None, "stopped_safe", f"stopped at {last.t:.1f} s inside the goal region as measured, where the " \
                                     "true trailer is not"
    after = replans.after_stop(t, measured, safety.max_replans)
    if isinstance(after, Plan):
        safety.resume()
        return after, None, ""
    return None, "stopped_safe", f"stopped at {last.t:.1f} s: {last.reason}; {after}"


def _retarget(controller: Controller, plan: Plan, t: float, believed) -> Reference:
    """The new plan as the controller's reference from time ``t``."""
    reference = Reference.of_plan(plan, believed, t0=t)
    controller.retarget(reference)
    return reference


def run(label: str, setup: LoopSetup, controller: Controller, sinks: Iterable[Sink],
        stop: Callable[[], bool] = lambda: False, replanning: Replanning | None = None,
        safety: SafetyLayer | None = None) -> RunResult:
    """Drive one run to the goal, a failure or the time limit, streaming every tick to the sinks.

    ``stop`` is asked before every tick; when it says so (or a ``KeyboardInterrupt`` arrives) the run ends
    with outcome 'interrupted', every sink having seen every finished tick. With ``replanning`` (and a
    controller that can ``retarget``) the loop plans again from the measured state when a trigger fires.
    With ``safety`` (a fresh layer for this run) every command passes the safety layer first; when it has stopped
    the rig, the loop replans from there (``safety.max_replans`` such plans at most), and ends the
    run 'stopped_safe' when it cannot.
    """
    sinks = list(sinks)
    reference, plant, real = setup.reference, setup.plant, setup.realisation
    p, dt = plant.params, plant.period
    state = PlantState(real.initial_state(reference.x[0], p), reference.initial_steer)
    rows: list[StepRecord] = []
    outcome, last_u, last_diag = "time_limit", np.array([0.0, state.steer]), None
    hitch_bias = 0.0  # the observer's latest estimate of the hitch sensor's bias [rad]
    gnss = isinstance(controller, TrailerObserving)
    replans = _ReplanState(replanning if isinstance(controller, Retargetable) else None)
    k, leg = 0, 0  # leg: which leg of the plan the rig drives (:func:`stack.core.reference.next_leg`)
    waited, hit = 0.0, ""  # time spent waiting for moving obstacles extends the run by as much
    stopped_reason = ""
    try:
        while k < setup.max_ticks(reference, waited):
            if stop():
                outcome = "interrupted"
                break
            t = k * dt
            state = _pushed(state, real, k)
            measured = real.measure(state.x, k)
            fix = real.trailer_fix(state.x, p, k) if gnss else None
            if fix is not None:
                controller.observe_trailer(t, fix)
            new_plan, ending, verdict = None, None, None
            if safety is not None:
                safety.observe(_unbiased(measured, hitch_bias))
            if safety is not None and safety.standing:
                new_plan, ending, stopped_reason = _after_stop(safety, replans, t, _unbiased(measured, hitch_bias),
                                                               state.x, setup.goal, p)
            elif safety is None or not safety.stopping:
                why = replans.due(t, reference, leg, measured, last_diag, dt)
                avoid = tuple(o.polygon_at(t) for o in plant.moving) if why == "moving" else ()
                new_plan = replans.attempt(t, _unbiased(measured, hitch_bias), avoid) if why else None
            if new_plan is not None:
                reference, leg = _retarget(controller, new_plan, t, replans.vehicle), 0
            if ending is not None:
                u, diag = safety.sent(np.array([0.0, last_u[1]])), Diagnostics(status=f"safety stop: {ending}")
            elif safety is not None and safety.stopping:
                u, diag = safety.ramp(), Diagnostics(status="safety stop")
            else:
                out = controller.step(t, measured)
                u, diag = _checked(out.u, out.diagnostics, last_u)
                if safety is not None:
                    verdict = safety.check(t, u, diag.predicted, diag.geometry_uncertainty, diag.geometry)
                    u = verdict.u
            tick = real.tick_input(k)
            speed, wheel = plant.delivered(state, u, tick)
            leg = next_leg(reference, leg, speed, setup.sim.stop_speed, trailer_axle(state.x, p))
            e_ct, e_yaw = tracking_errors(reference, state.x, p, np.array([leg]))
            clearance = float(plant.checker.clearance(state.x))
            moving = plant.moving_clearance(state, t)
            rec = StepRecord(label, k, t, state.x.copy(), measured, u.copy(), np.array([speed, wheel]),
                             reference.state_at(t), float(e_ct[0]), float(e_yaw[0]), clearance, diag, new_plan,
                             float(moving.min()) if moving.size else np.inf,
                             verdict.clearance if verdict is not None else np.inf,
                             safety is not None and (verdict is None or verdict.stop is not None),
                             verdict.stop if verdict is not None else None)
            rows.append(rec)
            for s in sinks:
                s.step(rec)
            waited += dt if diag.yielding else 0.0
            outcome = _end(setup, reference, state, clearance, moving, t, u, diag) or ending or outcome
            if outcome != "time_limit":
                hit = plant.hit(state, moving) if outcome == "collision" else ""
                break
            state = plant.step(state, u, tick)
            state = PlantState(state.x + real.process_noise[k], state.steer)
            last_u, last_diag, k = u, diag, k + 1
            hitch_bias = diag.geometry.hitch_bias if diag.geometry is not None else hitch_bias
    except KeyboardInterrupt:
        outcome = "interrupted"
    return _result(label, rows, outcome, replans.times, hit, tuple(safety.stops) if safety is not None else (),
                   stopped_reason if outcome == "stopped_safe" else "")


def _result(label: str, rows: list[StepRecord], outcome: str, replan_times: list[float], hit: str,
            stops: tuple = (), stopped_reason: str = "") -> RunResult:
    def col(f, shape=()):
        return np.array([f(r) for r in rows], dtype=float).reshape((len(rows),) + shape)

    return RunResult(
        run=label, t=col(lambda r: r.t), x=col(lambda r: r.x, (4,)), x_measured=col(lambda r: r.x_measured, (4,)),
        u_command=col(lambda r: r.u_command, (2,)), u_applied=col(lambda r: r.u_applied, (2,)),
        e_ct=col(lambda r: r.e_ct), e_yaw=col(lambda r: r.e_yaw), clearance=col(lambda r: r.clearance),
        solve_ms=col(lambda r: r.diagnostics.solve_ms), iterations=col(lambda r: r.diagnostics.iterations),
        failed=np.array([r.diagnostics.failed for r in rows], dtype=bool), outcome=outcome,
        replan_times=np.asarray(replan_times, dtype=float), moving_clearance=col(lambda r: r.moving_clearance),
        yielding=np.array([r.diagnostics.yielding for r in rows], dtype=bool), hit=hit, stops=stops,
        stopped_reason=stopped_reason, safety_clearance=col(lambda r: r.safety_clearance),
        stopping=np.array([r.stopping for r in rows], dtype=bool),
        geometry=np.array([r.diagnostics.geometry.row() if r.diagnostics.geometry is not None
                           else np.full(len(GEOMETRY_COLUMNS), np.nan) for r in rows]).reshape(len(rows), -1))
