"""The closed loop: the only place where planning, control, sim and sinks meet.

Each tick: measure -> controller.step -> disturb -> plant.step -> StepRecord -> every sink.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable, Iterable

import numpy as np

from stack.core.config import Goal, SimConfig
from stack.core.goal import in_goal
from stack.core.records import Controller, RunResult, Sink, StepRecord
from stack.core.reference import Reference, tracking_errors
from stack.core.world import FootprintChecker
from stack.sim.disturbances import Realisation
from stack.sim.plant import Plant, PlantState, TickInput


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

    @property
    def max_ticks(self) -> int:
        """Ticks until the time limit: the plan's duration plus the settle time, capped."""
        horizon = min(self.reference.duration + self.sim.settle_time, self.sim.time_limit)
        return int(np.ceil(horizon / self.plant.period)) + 1


def _tick_input(real: Realisation, k: int) -> TickInput:
    rate = np.zeros(4)
    rate[3] = real.yaw_rate_noise[k]
    return TickInput(real.steer_bias + real.steer_noise[k], real.speed_scale, rate)


def run(label: str, setup: LoopSetup, controller: Controller, sinks: Iterable[Sink],
        stop: Callable[[], bool] = lambda: False) -> RunResult:
    """Drive one run to the goal, a failure or the time limit, streaming every tick to the sinks.

    ``stop`` is asked before every tick; when it says so (or a ``KeyboardInterrupt`` arrives) the run ends
    with outcome 'interrupted', every sink having seen every finished tick.
    """
    sinks = list(sinks)
    ref, plant, real = setup.reference, setup.plant, setup.realisation
    checker: FootprintChecker = plant.checker
    p = plant.params
    dt = plant.period
    state = PlantState(real.initial_state(ref.x[0], p), float(ref.u[0, 1]))
    rows: list[StepRecord] = []
    outcome = "time_limit"
    last_u = np.array([0.0, state.steer])
    try:
        for k in range(min(setup.max_ticks, real.ticks)):
            if stop():
                outcome = "interrupted"
                break
            t = k * dt
            if k == real.push_tick:
                x = state.x.copy()
                x[0:2] += real.push[0:2]
                x[3] += real.push[2]
                state = PlantState(x, state.steer)
            measured = state.x + real.measurement_noise[k]
            out = controller.step(t, measured)
            u, diag = np.asarray(out.u, dtype=float), out.diagnostics
            if u.shape != (2,) or not np.all(np.isfinite(u)):
                # Never send NaN to the plant: stop where we are and say so.
                u = np.array([0.0, last_u[1]])
                diag = dataclasses.replace(diag, status="non-finite command replaced", failed=True)
            tick = _tick_input(real, k)
            speed, wheel = plant.delivered(state, u, tick)
            e_ct, e_yaw = tracking_errors(ref, state.x, p)
            rec = StepRecord(label, k, t, state.x.copy(), measured, u.copy(), np.array([speed, wheel]),
                             ref.state_at(t), float(e_ct[0]), float(e_yaw[0]), float(checker.clearance(state.x)),
                             diag)
            rows.append(rec)
            for s in sinks:
                s.step(rec)
            event = plant.event(state) or ("controller_failure" if diag.abort else None)
            if event is not None:
                outcome = event
                break
            # At a standstill or creeping: a tracker holding the last reference point answers measurement
            # noise with centimetre-per-second corrections and would never command exactly zero.
            if t >= ref.duration - 1e-9 and in_goal(state.x, setup.goal, p) and abs(u[0]) <= setup.sim.stop_speed:
                outcome = "goal"
                break
            state = plant.step(state, u, tick)
            last_u = u
            state = PlantState(state.x + real.process_noise[k], state.steer)
    except KeyboardInterrupt:
        outcome = "interrupted"
    return _result(label, rows, outcome)


def _result(label: str, rows: list[StepRecord], outcome: str) -> RunResult:
    def col(f, shape=()):
        return np.array([f(r) for r in rows], dtype=float).reshape((len(rows),) + shape)

    return RunResult(
        run=label, t=col(lambda r: r.t), x=col(lambda r: r.x, (4,)), x_measured=col(lambda r: r.x_measured, (4,)),
        u_command=col(lambda r: r.u_command, (2,)), u_applied=col(lambda r: r.u_applied, (2,)),
        e_ct=col(lambda r: r.e_ct), e_yaw=col(lambda r: r.e_yaw), clearance=col(lambda r: r.clearance),
        solve_ms=col(lambda r: r.diagnostics.solve_ms), iterations=col(lambda r: r.diagnostics.iterations),
        failed=np.array([r.diagnostics.failed for r in rows], dtype=bool), outcome=outcome)
