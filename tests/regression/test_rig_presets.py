"""Each rig preset plans a reverse into a bay sized for it and its closed loop reaches the goal."""

from __future__ import annotations

import pytest

from stack.core.rigs import PRESETS
from stack.pipeline import run_scenario
from stack.scenario import parse


def bay_scenario(name: str) -> dict:
    """A bay between two parked cars, 1.2 m wider than the trailer and 1.5 m deeper, the rig starting straight
    1 m to the side of it, far enough out for the trailer to bend in and straighten again."""
    v = PRESETS[name].vehicle
    width, depth = v.trailer_width + 1.2, v.trailer_length + 1.5
    rig = v.trailer_wheelbase + v.hitch_offset + v.wheelbase + v.front_overhang + v.trailer_rear
    side = [{"box": [s * (0.5 * width + 1.25), -0.5 * depth, depth, 2.5, 90]} for s in (-1, 1)]
    return {"name": f"bay_{name}", "vehicle": {"preset": name},
            "map": {"bounds": [-8.0, -depth - 1.0, 8.0, 2.0 * rig + 4.0], "obstacles": side},
            "start": {"x": 1.0, "y": 0.8 * rig, "yaw_deg": 90},
            "goal": {"x": 0.0, "y": -depth + v.trailer_rear + 0.6, "yaw_deg": 90},
            "controller": {"compiled": False}}


# The semitrailers are left out of this car-sized layout (16 m wide, the start 1 m to the side at 0.8 rig lengths: an
# S-curve of a 16-21 m rig in 13-17 m). Measured 2026-12-22 with the rig-scaled defaults: both end stopped_safe
# beside the bay's side. Their case is the dock below.
CASES = [name for name in PRESETS if not PRESETS[name].vehicle.fifth_wheel]
SEMITRAILERS = [name for name in PRESETS if PRESETS[name].vehicle.fifth_wheel]


def dock_scenario(name: str) -> dict:
    """A door between two parked semitrailers 5 m to each side (door spacing 5 m), the dock face at y = 0, the rig
    straight 20 m out and 1 m to the side, facing away from the dock: its trailer must end 0.3 m from the face."""
    v = PRESETS[name].vehicle
    length = v.trailer_length
    reach = v.front_overhang + v.wheelbase + v.hitch_offset + v.trailer_wheelbase + v.trailer_rear
    parked = [{"box": [s * 5.0, -0.3 - 0.5 * length, length, 2.6, 90]} for s in (-1, 1)]
    goal_y = -(0.3 + v.trailer_rear)
    return {"name": f"dock_{name}", "vehicle": {"preset": name},
            "map": {"bounds": [-20.0, -(reach + 27.0), 20.0, 1.0], "resolution": 0.2,
                    "obstacles": parked + [{"box": [0.0, 0.5, 40.0, 1.0, 0]}]},
            "start": {"x": 1.0, "y": goal_y - 20.0, "yaw_deg": -90},
            "goal": {"x": 0.0, "y": goal_y, "yaw_deg": -90, "tolerance": {"position": 0.3, "yaw_deg": 3}}}


@pytest.mark.parametrize("name", SEMITRAILERS)
def test_a_semitrailer_reverses_to_a_dock_between_parked_trailers_in_closed_loop(name):
    """Measured 2026-12-22 (seed 0, the scenario's default disturbances): final 0.163 / 0.104 m, minimum clearance
    0.219 / 0.225 m (EU / 53 ft); the open-loop replay collides in both. Held to half that clearance."""
    sc = parse(dock_scenario(name), f"<dock {name}>")
    assert sc.planner.step_length > 1.0  # the rig-scaled defaults, not the car's
    out = run_scenario(sc, 0, [])
    assert out.plan is not None and out.plan.refine.refined, out.failure
    closed, replay = out.metrics["runs"]["closed_loop"], out.metrics["runs"]["open_loop"]
    assert closed["outcome"] == "goal", closed
    assert closed["final_position_error_m"] <= sc.goal.tolerance.position
    assert closed["min_clearance_m"] >= 0.11
    assert replay["outcome"] != "goal"


@pytest.mark.parametrize("name", CASES)
def test_preset_reverses_into_a_bay_in_closed_loop(name):
    sc = parse(bay_scenario(name), f"<bay {name}>")
    out = run_scenario(sc, 0, [])
    assert out.plan is not None, out.failure
    closed = out.metrics["runs"]["closed_loop"]
    assert closed["outcome"] == "goal", closed
    assert not closed["collision"] and not closed["jackknife"]
    assert closed["final_position_error_m"] <= sc.goal.tolerance.position
