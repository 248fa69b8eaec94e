"""Drivable plans: with every disturbance off, replaying a shipped scenario's plan lands where the plan ends.

The plan is the refined trajectory, on the rig model the plant integrates, so nothing but integration round-off
separates the replay from the plan. Thresholds: the drivable-plans issue's 2 cm and 0.5 deg (measured 0.0000 m and
0.000 deg on every shipped scenario, see thresholds.yaml), and the actuator's own rate limit for the steering.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from stack.core.config import DisturbanceConfig, ModelError, SensorsConfig
from stack.core.kinematics import trailer_axle
from stack.pipeline import run_scenario
from stack.scenario import load

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.yaml"))
NOTHING = DisturbanceConfig(steer_bias=0.0, steer_noise=0.0, speed_scale_error=0.0, trailer_yaw_rate_noise=0.0,
                            process_noise_position=0.0, process_noise_yaw=0.0, initial_offset=0.0,
                            initial_yaw_offset=0.0, model_error=ModelError(0.0, 0.0, 0.0, 0.0))


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_the_replay_of_the_plan_ends_where_the_plan_ends_when_nothing_disturbs_it(path):
    sc = load(path)
    # Moving obstacles are no disturbance of the plan's drivability (the planner does not see them): without them
    # here; tests/regression/test_closed_loop.py has the replay meet them.
    sc = dataclasses.replace(sc, disturbances=NOTHING, sensors=SensorsConfig.exact(), map=dataclasses.replace(sc.map, moving=()))
    out = run_scenario(sc, 0, [])
    plan = out.plan
    assert plan is not None and plan.refine is not None and plan.refine.refined, plan.refine
    replay = out.results["open_loop"]
    assert replay.outcome == "goal", replay.outcome
    miss = trailer_axle(replay.x[-1], sc.vehicle) - trailer_axle(plan.x[-1], sc.vehicle)
    assert float(np.hypot(*miss)) <= 0.02
    assert math.degrees(abs(replay.x[-1, 3] - plan.x[-1, 3])) <= 0.5
    assert out.metrics["plan"]["max_steer_rate_deg_s"] <= math.degrees(sc.vehicle.max_steer_rate) + 1e-6
    # The search path itself is not drivable: its steering jumps far beyond the actuator's rate.
    search_rate = np.abs(np.diff(plan.search.u[:-1, 1])).max() / plan.dt
    assert search_rate > 2.0 * sc.vehicle.max_steer_rate
