"""One scenario end to end: plan, then drive the same simulated rig twice under the same disturbances.

First the open-loop replay of the planned inputs, then NMPC feedback; every tick goes to the sinks. Knows
nothing of folders or exit codes (that is the CLI's business).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Iterable

import numpy as np

from stack.control import NmpcTracker, OpenLoopReplay
from stack.core.config import ControllerConfig
from stack.core.grid import DistanceField, distance_field, inflate, rasterise
from stack.core.plan import Plan, PlanningFailed
from stack.core.records import Controller, RunContext, RunResult, Sink
from stack.core.reference import Reference
from stack.core.vehicle import VehicleParams
from stack.core.world import FootprintChecker
from stack.loop import LoopSetup, run
from stack.metrics import failed_plan_metrics, plan_metrics, result_metrics
from stack.planning import plan as run_planner
from stack.scenario import Scenario, dump
from stack.sim.disturbances import realise
from stack.sim.plant import Plant

RUNS = ("open_loop", "closed_loop")

TrackerFactory = Callable[[Reference, VehicleParams, ControllerConfig, DistanceField], Controller]
"""Builds the closed-loop controller of a run: ``(reference, vehicle, controller config, distance field)``."""


def default_tracker(reference: Reference, vehicle: VehicleParams, cfg: ControllerConfig,
                    field: DistanceField) -> Controller:
    """An :class:`NmpcTracker` that builds its own problem."""
    return NmpcTracker(reference, vehicle, cfg, field)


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


def run_scenario(sc: Scenario, seed: int, sinks: Iterable[Sink], progress: Callable[[str], None] = lambda s: None,
                 clock: Callable[[], float] = time.perf_counter, stop: Callable[[], bool] = lambda: False,
                 make_tracker: TrackerFactory | None = None) -> Outcome:
    """Plan and run both controllers; sinks get everything. Sinks are NOT closed here (the caller does).

    ``stop`` is polled every tick of the runs (see :func:`stack.loop.run`); ``make_tracker`` builds the
    closed-loop controller (default :func:`default_tracker`; a sweep worker passes one reusing its solvers).
    """
    make_tracker = make_tracker or default_tracker
    sinks = list(sinks)
    world, vehicle = sc.world, sc.vehicle
    grid = rasterise(world)
    inflated = inflate(grid, vehicle.inflation_radius)
    checker = FootprintChecker.build(world, vehicle)
    metrics: dict = {"schema": 1, "scenario": sc.name, "seed": seed}
    progress(f"planning ({sc.planner.algorithm})")
    try:
        plan = run_planner(world, vehicle, sc.start, sc.goal, sc.planner, clock)
    except PlanningFailed as e:
        metrics["plan"] = failed_plan_metrics(e.stats)
        ctx = RunContext(sc.name, seed, dump(sc), world, vehicle, grid, inflated, None, e.explored, sc.goal, ())
        for s in sinks:
            s.begin(ctx)
        return Outcome(metrics, None, e, {}, False)
    metrics["plan"] = plan_metrics(plan, sc.goal, vehicle, checker)
    ctx = RunContext(sc.name, seed, dump(sc), world, vehicle, grid, inflated, plan, plan.explored, sc.goal, RUNS)
    for s in sinks:
        s.begin(ctx)
    reference = Reference.from_samples(plan.t, plan.x, plan.u, vehicle)
    period = sc.controller.dt
    plant = Plant(vehicle, period, sc.sim.substeps, checker)
    ticks = int(np.ceil(min(reference.duration + sc.sim.settle_time, sc.sim.time_limit) / period)) + 2
    realisation = realise(sc.disturbances, ticks, period, np.random.default_rng(seed))
    setup = LoopSetup(reference, plant, realisation, sc.goal, sc.sim)
    results: dict[str, RunResult] = {}
    metrics["runs"] = {}
    for label in RUNS:
        progress(f"{label} run")
        if label == "open_loop":
            controller = OpenLoopReplay(reference)
        else:
            controller = make_tracker(reference, vehicle, sc.controller, distance_field(grid))
        result = run(label, setup, controller, sinks, stop)
        m = result_metrics(result, sc.goal, vehicle)
        results[label] = result
        metrics["runs"][label] = m
        for s in sinks:
            s.end_run(result, m)
        if result.outcome == "interrupted":
            return Outcome(metrics, plan, None, results, True)
    return Outcome(metrics, plan, None, results, False)
