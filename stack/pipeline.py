"""One scenario end to end: plan, then drive the same simulated rig twice under the same disturbances.

First the open-loop replay of the planned inputs, then NMPC feedback; every tick goes to the sinks. Knows
nothing of folders or exit codes (that is the CLI's business).
"""

from __future__ import annotations

import dataclasses
import functools
import time
from dataclasses import dataclass
from typing import Callable, Iterable

import numpy as np

from stack.control import NmpcTracker, OpenLoopReplay
from stack.core.angles import wrap_angle
from stack.core.config import ControllerConfig, PlannerConfig, StartPose
from stack.core.kinematics import trailer_axle
from stack.core.map_context import MapContext
from stack.core.plan import Plan, PlanningFailed
from stack.core.records import Controller, RunContext, RunResult, Sink
from stack.core.reference import Reference
from stack.core.rig import actual_vehicle
from stack.core.vehicle import VehicleParams
from stack.loop import LoopSetup, Replanning, run
from stack.metrics import failed_plan_metrics, geometry_metrics, plan_metrics, result_metrics
from stack.optim.compiled import CodeCache
from stack.planning import PlannerCache, clearance_cap
from stack.planning import plan as run_planner
from stack.safety import SafetyLayer
from stack.scenario import Scenario, dump
from stack.sim.disturbances import realise
from stack.sim.plant import Plant

RUNS = ("open_loop", "closed_loop")

TrackerFactory = Callable[[Reference, VehicleParams, ControllerConfig, MapContext], Controller]
"""Builds the closed-loop controller of a run: ``(reference, believed vehicle, controller config, map)``."""


def default_tracker(reference: Reference, vehicle: VehicleParams, cfg: ControllerConfig,
                    world: MapContext, code: CodeCache | None = None) -> Controller:
    """An :class:`NmpcTracker` that builds its own problem (a compiled one from ``code`` when configured)."""
    return NmpcTracker(reference, vehicle, cfg, world.obstacles, code=code, moving=world.world.moving)


def build_map(sc: Scenario) -> MapContext:
    """The scenario's map in every form, built once (the exact clearance grid as far as the planner needs)."""
    return MapContext.build(sc.world, sc.vehicle, clearance_cap(sc.vehicle, sc.planner))


@dataclass(frozen=True, slots=True)
class Outcome:
    """What a scenario run produced."""

    metrics: dict
    """The content of metrics.json."""
    plan: Plan | None
    """The plan, None when planning failed."""
    failure: PlanningFailed | None
    """Why there is no plan."""
    results: dict[str, RunResult]
    """Finished runs by label (possibly fewer than two after an interrupt)."""
    interrupted: bool
    """True when Ctrl-C or SIGTERM cut the work short."""
    map: MapContext
    """The map the run used (for the files written after it)."""
    rig: VehicleParams
    """The simulated rig (the believed vehicle plus the model error)."""


@dataclass(frozen=True, slots=True)
class Prepared:
    """What a run does before it drives: its map in every form and its plan, or why there is none.

    Disturbance seeds change only what reality does, so a sweep worker keeps this for the next run of the same
    map, rig, start, goal and planner (:mod:`stack.sweep.execute`) instead of planning the same plan again.
    """

    map: MapContext
    """The map the run uses."""
    plan: Plan | None
    """The plan, None when planning failed."""
    failure: PlanningFailed | None
    """Why there is no plan."""


def prepare(sc: Scenario, cache: PlannerCache, clock: Callable[[], float] = time.perf_counter) -> Prepared:
    """Build the map and plan ``sc`` (its kernels and solvers from ``cache``)."""
    world = build_map(sc)
    try:
        return Prepared(world, run_planner(world, sc.vehicle, sc.start, sc.goal, sc.planner, clock, cache), None)
    except PlanningFailed as e:
        return Prepared(world, None, e)


Preparer = Callable[[Scenario, PlannerCache], Prepared]
"""Gives a run its map and plan (:func:`prepare`, or an earlier run's of the same problem), with the planner's
cache."""


def _loop_setup(sc: Scenario, world: MapContext, rig: VehicleParams, reference: Reference, seed: int) -> LoopSetup:
    """The plant of the simulated rig and the disturbances both runs meet."""
    period = sc.controller.dt
    plant = Plant(rig, period, sc.sim.substeps, world.checker_for(rig), sc.disturbances.model_error.steer_lag,
                  world.world.moving)
    # Room for replans to lengthen the run (each kind's samples do not depend on how many are drawn).
    wait = sc.controller.cusp.max_wait
    horizon = reference.duration + sc.sim.settle_time + len(reference.cusps) * wait
    ticks = int(np.ceil(min(3.0 * horizon, sc.sim.time_limit) / period)) + 2
    realisation = realise(sc.disturbances, ticks, period, np.random.SeedSequence(seed), sc.sensors)
    return LoopSetup(reference, plant, realisation, sc.goal, sc.sim, wait)


def safety_layer(sc: Scenario, world: MapContext) -> SafetyLayer | None:
    """A fresh safety layer for one closed-loop run (None with ``safety.enabled`` off): the believed bodies on the
    map."""
    if not sc.safety.enabled:
        return None
    return SafetyLayer(sc.safety, sc.vehicle, world.checker, sc.controller.dt)


def start_from_state(x: np.ndarray, vehicle: VehicleParams) -> StartPose | None:
    """The planner's start pose of a rig state (None where the hitch is beyond what a plan may start from)."""
    hitch = float(wrap_angle(x[2] - x[3]))
    if abs(hitch) > vehicle.max_hitch:
        return None
    tx, ty = trailer_axle(np.asarray(x, dtype=float), vehicle)
    return StartPose(float(tx), float(ty), float(wrap_angle(x[3])), hitch)


def _replanning(sc: Scenario, world: MapContext, vehicle: VehicleParams, clock,
                cache: PlannerCache) -> Replanning:
    """The closed loop's replanning: the scenario's planner (refinement included) from the measured state, on the
    map with the standing polygons it is given added (the map built again for them)."""

    def plan_from(measured: np.ndarray, avoid: tuple = (), rig: VehicleParams = vehicle,
                  cfg: PlannerConfig = sc.planner) -> Plan | str:
        start = start_from_state(measured, rig)
        if start is None:
            return "the hitch is beyond what a plan may start from"
        # The map's checks hold the rig's bodies: one estimated anew gets its own.
        here = world if not avoid and rig == vehicle else \
            MapContext.build(world.world.with_obstacles(avoid) if avoid else world.world, rig, world.clearance.cap)
        try:
            return run_planner(here, rig, start, sc.goal, cfg, clock, cache)
        except PlanningFailed as e:
            return f"{e.reason}, {e.stats.expansions} expansions"

    # Stopped short of something, a reverse-only planner can only reverse on into it: a driver pulls forward.
    recovery = dataclasses.replace(sc.planner, allow_forward=True) if sc.safety.replan_forward else sc.planner
    return Replanning(sc.controller.replan, plan_from, vehicle,
                      lambda measured, rig: plan_from(measured, (), rig, recovery))


def run_scenario(sc: Scenario, seed: int, sinks: Iterable[Sink], progress: Callable[[str], None] = lambda s: None,
                 clock: Callable[[], float] = time.perf_counter, stop: Callable[[], bool] = lambda: False,
                 make_tracker: TrackerFactory | None = None, planner_cache: PlannerCache | None = None,
                 preparer: Preparer | None = None, background_compile: bool = False) -> Outcome:
    """Plan and run both controllers; sinks get everything. Sinks are NOT closed here (the caller does).

    ``stop`` is polled every tick of the runs (see :func:`stack.loop.run`); ``make_tracker`` builds the
    closed-loop controller (default :func:`default_tracker`; a sweep worker passes one reusing its solvers);
    ``planner_cache`` keeps the planner's built kernels and solvers (a sweep worker passes its own; default a
    fresh one whose compile notices go to ``progress``). ``preparer`` gives the map and plan, where the
    planning would be (default :func:`prepare`; a sweep worker's may hand back an earlier run's).
    ``background_compile``: code this machine has not compiled yet is compiled in a detached process while this run
    goes on interpreted (``stack-run``: a first run shows its result without waiting for the compiler).
    """
    # One cache for the run's compiled code, so a missing compiler is said once, not once per user.
    code = CodeCache.default(progress, background=background_compile)
    make_tracker = make_tracker or functools.partial(default_tracker, code=code)
    sinks = list(sinks)
    vehicle = sc.vehicle
    rig = actual_vehicle(vehicle, sc.disturbances.model_error)
    metrics: dict = {"schema": 1, "scenario": sc.name, "seed": seed}
    progress(f"planning ({sc.planner.algorithm})")
    cache = planner_cache if planner_cache is not None else PlannerCache.default(code=code)
    prepared = preparer(sc, cache) if preparer is not None else prepare(sc, cache, clock)
    world, plan = prepared.map, prepared.plan

    def begin(plan: Plan | None, explored, runs: tuple[str, ...]) -> None:
        if not sinks:  # the resolved scenario's text is for the sinks alone (a YAML dump per run, measured 35 ms)
            return
        ctx = RunContext(sc.name, seed, dump(sc), world.world, vehicle, rig, world.grid, world.inflated, plan,
                         explored, sc.goal, runs)
        for s in sinks:
            s.begin(ctx)

    if plan is None:
        e = prepared.failure
        metrics["plan"] = failed_plan_metrics(e.stats)
        begin(None, e.explored, ())
        return Outcome(metrics, None, e, {}, False, world, rig)
    metrics["plan"] = plan_metrics(plan, sc.goal, vehicle, world.checker)
    begin(plan, plan.explored, RUNS)
    reference = Reference.of_plan(plan, vehicle)
    setup = _loop_setup(sc, world, rig, reference, seed)
    results: dict[str, RunResult] = {}
    metrics["runs"] = {}
    for label in RUNS:
        progress(f"{label} run")
        if label == "open_loop":
            controller = OpenLoopReplay(reference)
        else:
            controller = make_tracker(reference, vehicle, sc.controller, world)
        closed = label == "closed_loop"
        result = run(label, setup, controller, sinks, stop, _replanning(sc, world, vehicle, clock, cache) if closed
                     else None, safety_layer(sc, world) if closed else None)
        m = {**result_metrics(result, sc.goal, rig), "replans": int(len(result.replan_times))}
        results[label] = result
        metrics["runs"][label] = m
        for s in sinks:
            s.end_run(result, m)
        geometry = geometry_metrics(result, vehicle, rig, sc.sensors.hitch_angle.bias) if closed else None
        if geometry is not None:
            metrics["geometry"] = geometry
        if result.outcome == "interrupted":
            return Outcome(metrics, plan, None, results, True, world, rig)
    return Outcome(metrics, plan, None, results, False, world, rig)
