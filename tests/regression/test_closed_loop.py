"""Closed-loop regression: every shipped scenario, both controllers, its own disturbances, held to thresholds.yaml.

The thresholds live in one reviewed file beside this one; a scenario added to scenarios/ without an entry there
fails here until someone measures it and writes its numbers down.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
import yaml

from stack.core.config import DisturbanceConfig, ModelError, SensorsConfig
from stack.pipeline import run_scenario
from stack.scenario import load

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.yaml"))
THRESHOLDS = yaml.safe_load((Path(__file__).parent / "thresholds.yaml").read_text(encoding="utf-8"))
CASES = [(p, seed) for p in SCENARIOS for seed in THRESHOLDS["defaults"]["seeds"]]


@pytest.fixture(scope="module")
def outcomes():
    """Each (scenario, seed) is run once and shared by the tests below."""
    cache: dict = {}

    def get(path: Path, seed: int, solver: str | None = None):
        if (path, seed, solver) not in cache:
            sc = load(path)
            if solver is not None:
                sc = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, solver=solver))
            cache[path, seed, solver] = (sc, run_scenario(sc, seed, []))
        return cache[path, seed, solver]

    return get


def limits(name: str) -> dict:
    assert name in THRESHOLDS["scenarios"], f"no thresholds for scenario '{name}': measure it, add it to thresholds.yaml"
    return {**THRESHOLDS["defaults"], **THRESHOLDS["scenarios"][name]}


@pytest.mark.parametrize("path,seed", CASES, ids=[f"{p.stem}-seed{s}" for p, s in CASES])
def test_nmpc_tracks_the_plan_into_the_goal(path, seed, outcomes):
    _assert_tracks(*outcomes(path, seed))


@pytest.mark.parametrize("path,seed", CASES, ids=[f"{p.stem}-seed{s}" for p, s in CASES])
def test_the_real_time_iteration_tracks_within_the_same_thresholds(path, seed, outcomes):
    # controller.solver: rti, one Gauss-Newton QP per period: held to the IPOPT tracker's numbers (bench/nmpc.py
    # measured its settled RMS within 1 mm of IPOPT's on every shipped scenario).
    _assert_tracks(*outcomes(path, seed, "rti"))


def _assert_tracks(sc, out) -> None:
    lim = limits(sc.name)
    assert out.plan is not None, f"no plan: {out.failure.reason}"
    cl = out.metrics["runs"]["closed_loop"]
    assert cl["outcome"] == "goal" and cl["reached_goal"]
    assert not cl["collision"] and not cl["jackknife"]
    assert cl["min_clearance_m"] >= lim["min_clearance_m"], cl["min_clearance_m"]
    assert cl["rms_cross_track_m"] <= lim["rms_cross_track_max_m"], cl["rms_cross_track_m"]
    assert cl["rms_cross_track_settled_m"] <= lim["rms_cross_track_settled_max_m"], cl["rms_cross_track_settled_m"]
    assert cl["max_cross_track_m"] <= lim["max_cross_track_max_m"], cl["max_cross_track_m"]
    assert cl["final_position_error_m"] <= sc.goal.tolerance.position
    assert cl["final_yaw_error_deg"] <= math.degrees(sc.goal.tolerance.yaw)
    assert cl["solver_failures"] == 0
    if sc.map.moving:
        shortfall = lim["moving_clearance_shortfall_m"]
        assert cl["min_moving_distance_m"] >= sc.controller.moving_clearance - shortfall, cl["min_moving_distance_m"]


@pytest.mark.parametrize("path,seed", CASES, ids=[f"{p.stem}-seed{s}" for p, s in CASES])
def test_replaying_the_plan_open_loop_does_far_worse_on_the_same_disturbances(path, seed, outcomes):
    sc, out = outcomes(path, seed)
    runs = out.metrics["runs"]
    ratio = runs["open_loop"]["rms_cross_track_m"] / runs["closed_loop"]["rms_cross_track_m"]
    assert ratio >= limits(sc.name)["ratio_open_over_closed_min"], ratio
    assert not runs["open_loop"]["reached_goal"]


MOVING = [p for p in SCENARIOS if load(p).map.moving]


@pytest.mark.parametrize("path", MOVING, ids=[p.stem for p in MOVING])
def test_without_disturbances_the_replay_hits_the_moving_obstacle_the_tracker_waits_for(path):
    # No disturbance at all: the replay drives the plan exactly, blind to who moves through it, and hits them
    # (measured: the pedestrian 0.14 m deep at 11.4 s, the car 0.02 m at 8.2 s); the tracker waits and reaches the
    # goal.
    sc = load(path)
    none = DisturbanceConfig(steer_bias=0.0, steer_noise=0.0, speed_scale_error=0.0, trailer_yaw_rate_noise=0.0,
                             process_noise_position=0.0, process_noise_yaw=0.0, initial_offset=0.0,
                             initial_yaw_offset=0.0, model_error=ModelError(0.0, 0.0, 0.0, 0.0))
    out = run_scenario(dataclasses.replace(sc, disturbances=none, sensors=SensorsConfig.exact()), 0, [])
    ol, cl = out.metrics["runs"]["open_loop"], out.metrics["runs"]["closed_loop"]
    names = {m.name for m in sc.map.moving}
    assert ol["outcome"] == "collision" and ol["hit"] in names, ol
    assert cl["outcome"] == "goal" and cl["moving_wait_s"] > 1.0
    assert cl["min_moving_distance_m"] >= sc.controller.moving_clearance - THRESHOLDS["defaults"][
        "moving_clearance_shortfall_m"]


def test_a_steering_bias_alone_defeats_the_replay_but_not_the_tracker():
    # One disturbance only, 1.5 deg of steering bias, on the parallel manoeuvre. Measured: the replay
    # jackknifes, the tracker reaches the goal with a cross-track RMS of a few centimetres.
    sc = load(ROOT / "scenarios" / "parallel.yaml")
    only_bias = DisturbanceConfig(steer_bias=math.radians(1.5), steer_noise=0.0, speed_scale_error=0.0,
                                  trailer_yaw_rate_noise=0.0, process_noise_position=0.0, process_noise_yaw=0.0,
                                  initial_offset=0.0, initial_yaw_offset=0.0, model_error=ModelError(0.0, 0.0, 0.0, 0.0))
    out = run_scenario(dataclasses.replace(sc, disturbances=only_bias, sensors=SensorsConfig.exact()), 0, [])
    ol, cl = out.metrics["runs"]["open_loop"], out.metrics["runs"]["closed_loop"]
    assert ol["jackknife"] or ol["collision"] or ol["max_cross_track_m"] > 0.5, ol
    assert cl["reached_goal"] and not cl["collision"] and not cl["jackknife"]
    assert cl["rms_cross_track_m"] < 0.05, cl["rms_cross_track_m"]
