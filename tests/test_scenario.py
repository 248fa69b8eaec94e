"""Scenario files (format v1): loading, defaults, the resolved round trip and every kind of bad file."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import jsonschema
import numpy as np
import pytest
import yaml

from stack.core.config import PlannerConfig, StartPose
from stack.core.params import file_key
from stack.core.vehicle import VehicleParams
from stack.scenario import IMAGE_KEYS, MAP_KEYS, SECTIONS, TOP_KEYS, Scenario, ScenarioError, dump, load, parse, to_dict

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.yaml"))
DATA = Path(__file__).resolve().parent / "data"
SCHEMA = json.loads((ROOT / "stack" / "schema" / "scenario.schema.json").read_text(encoding="utf-8"))

# Every file in tests/data/bad/: the key path the error must name ("" for file-level errors), a fragment of the
# message, and whether the JSON Schema can see the problem too (geometry and YAML-level ones it cannot).
BAD = {
    "unknown_key": ("vehicle.whee_base", "unknown key (did you mean 'wheelbase'?)", True),
    "unknown_top_key": ("planer", "unknown key (did you mean 'planner'?)", True),
    "unknown_nested_key": ("goal.tolerance.distance", "unknown key", True),
    "wrong_type": ("vehicle.wheelbase", "expected a number, got 'long'", True),
    "wrong_type_bool": ("start.yaw_deg", "expected a number, got True", True),
    "wrong_type_section": ("vehicle", "expected a mapping", True),
    "not_integer": ("planner.max_expansions", "expected an integer", True),
    "nan": ("vehicle.width", "expected a finite number", False),
    "inf": ("start.x", "expected a finite number", False),
    "negative_length": ("vehicle.trailer_wheelbase", "must be > 0.0", True),
    "zero_length": ("vehicle.wheelbase", "must be > 0.0", True),
    "zero_box": ("map.obstacles[0].box", "length and width must be > 0", True),
    "trailer_front_too_long": ("vehicle.trailer_front", "must be less than trailer_wheelbase", False),
    "limit_out_of_range": ("vehicle.max_steer_deg", "must be <= 80.0", True),
    "tolerance_out_of_range": ("goal.tolerance.position", "must be > 0.0", True),
    "bad_choice": ("planner.algorithm", "expected one of", True),
    "concave_polygon": ("map.obstacles[0].polygon", "must be convex", False),
    "bad_bounds": ("map.bounds", "x_max must exceed x_min", False),
    "start_outside_map": ("start", "lies outside map.bounds", False),
    "goal_outside_map": ("goal", "lies outside map.bounds", False),
    "start_in_collision": ("start", "footprint overlaps an obstacle", False),
    "start_off_edge": ("start", "overlaps an obstacle or the map edge", False),
    "goal_in_collision": ("goal", "footprint at the goal overlaps", False),
    "start_hitch_beyond_limit": ("start.hitch_deg", "exceeds vehicle.max_hitch_deg", False),
    "missing_goal": ("goal", "is required", True),
    "wrong_version": ("version", "reads scenario format 1", True),
    "version_bool": ("version", "reads scenario format 1", True),
    "bad_name": ("name", "usable as a folder name", True),
    "empty": ("", "the file is empty", False),
    "not_yaml": ("", "is not valid YAML", False),
    "not_a_mapping": ("", "expected a mapping", True),
    "not_utf8": ("", "is not UTF-8", False),
    "alias_bomb": ("", "YAML aliases (*a) are not allowed", False),
    "map_too_large": ("map", "exceed the limit", False),
    "model_error_too_large": ("disturbances.model_error", "the simulated rig's trailer body", False),
    "moving_times_not_increasing": ("map.moving[0].trajectory[2][0]", "times must increase", False),
    "moving_two_shapes": ("map.moving[0]", "exactly one of box", True),
    "moving_no_trajectory": ("map.moving[0].trajectory", "is required", True),
    "moving_nan": ("map.moving[0].trajectory[0][1]", "expected a finite number", False),
    "moving_duplicate_name": ("map.moving[1].name", "names must be unique", False),
    "moving_on_start": ("map.moving[0]", "overlaps the rig at its start", False),
    "moving_without_clearance": ("controller.clearance", "set it true or remove map.moving", False),
    "moving_bad_row": ("map.moving[0].trajectory[0]", "expected [t, x, y, yaw_deg]", True),
}


def _validator():
    return jsonschema.Draft202012Validator(SCHEMA)


def assert_same_scenario(a, b, path="scenario"):
    """Field-by-field equality with floats compared to 1e-9 (degrees are written rounded to 1e-10)."""
    if dataclasses.is_dataclass(a):
        assert type(a) is type(b), path
        for f in dataclasses.fields(a):
            if f.name != "source":
                assert_same_scenario(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}")
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same_scenario(x, y, f"{path}[{i}]")
    elif isinstance(a, float) and not isinstance(a, bool):
        assert b == pytest.approx(a, rel=1e-9, abs=1e-9), path
    else:
        assert a == b, path


# --- good files --------------------------------------------------------------------------------------------------

def test_both_shipped_scenarios_are_there():
    assert {p.stem for p in SCENARIOS} >= {"perpendicular", "parallel"}


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_shipped_scenarios_load(path):
    sc = load(path)
    assert isinstance(sc, Scenario)
    assert sc.name == path.stem
    assert sc.source == str(path)
    assert len(sc.map.obstacles) >= 2
    assert sc.world.bounds == sc.map.bounds


def test_perpendicular_values_are_read_in_file_units():
    sc = load(ROOT / "scenarios" / "perpendicular.yaml")
    assert sc.goal.yaw == pytest.approx(math.pi / 2)  # yaw_deg: 90
    assert sc.goal.tolerance.yaw == pytest.approx(math.radians(5.0))
    assert sc.start == StartPose(x=12.0, y=4.0, yaw=0.0, hitch=0.0)
    box = sc.map.obstacles[0]
    assert box.kind == "box" and box.values == (-4.0, -5.0, 5.0, 2.2, 90.0)
    # A 5 x 2.2 box turned by 90 deg: 2.2 wide along x, 5 long along y.
    poly = box.polygon()
    np.testing.assert_allclose(poly.max(axis=0) - poly.min(axis=0), [2.2, 5.0], atol=1e-12)


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_resolved_dump_reloads_to_an_equal_scenario(path, tmp_path):
    sc = load(path)
    text = dump(sc)
    resolved = tmp_path / f"{sc.name}.resolved.yaml"
    resolved.write_text(text, encoding="utf-8")
    again = load(resolved)
    assert_same_scenario(sc, again)
    # And the dump is a fixed point: dumping the re-read scenario gives the same text.
    assert dump(again) == text


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_resolved_dict_has_every_key(path):
    d = to_dict(load(path))
    assert list(d) == list(TOP_KEYS)
    for section, cls in SECTIONS.items():
        assert set(d[section]) == {file_key(f) for f in dataclasses.fields(cls)}, section
    # An image map is resolved to map_server's keys inline (every one, mode included), not to its ROS YAML.
    expected = set(MAP_KEYS) if "ros_yaml" not in path.read_text(encoding="utf-8") else {*IMAGE_KEYS, "obstacles", "moving"}
    assert set(d["map"]) == expected


def test_defaults_are_filled_in():
    sc = load(DATA / "minimal.yaml")
    assert sc.name == "minimal"  # from the file name
    assert sc.vehicle == VehicleParams()
    assert sc.planner == PlannerConfig()
    for section, cls in SECTIONS.items():
        if section not in ("start", "goal"):
            assert getattr(sc, section) == cls(), section
    assert sc.map.resolution == 0.1 and sc.map.obstacles == ()
    assert sc.start == StartPose(x=5.0, y=0.0, yaw=0.0, hitch=0.0)
    assert sc.goal.tolerance.position == 0.3 and sc.goal.tolerance.yaw == pytest.approx(math.radians(5.0))


def test_defaults_match_the_issue():
    # The defaults the format promises: the paper's Table V rig and a typical SUV + box trailer.
    v = VehicleParams()
    assert (v.wheelbase, v.hitch_offset, v.trailer_wheelbase) == (2.896, 1.159, 2.693)
    assert (v.width, v.front_overhang, v.rear_overhang) == (1.9, 0.9, 1.0)
    assert (v.trailer_width, v.trailer_front, v.trailer_rear) == (2.0, 2.0, 1.0)
    assert v.max_steer == pytest.approx(0.75) and v.max_virtual_steer == pytest.approx(0.5)
    assert v.max_hitch == pytest.approx(math.radians(60.0))


def test_empty_sections_mean_defaults():
    data = yaml.safe_load((DATA / "minimal.yaml").read_text())
    data["vehicle"] = None
    data["planner"] = {"paper": None}
    sc = parse(data, "mem.yaml")
    assert sc.vehicle == VehicleParams() and sc.planner == PlannerConfig()


def test_integer_settings_accept_whole_floats():
    data = yaml.safe_load((DATA / "minimal.yaml").read_text())
    data["planner"] = {"max_expansions": 500.0}
    sc = parse(data, "mem.yaml")
    assert sc.planner.max_expansions == 500 and isinstance(sc.planner.max_expansions, int)


def test_parse_names_its_source_in_errors():
    with pytest.raises(ScenarioError) as err:
        parse({"map": {"bounds": [0, 0, 1]}, "start": {}, "goal": {}}, "inline-source")
    assert str(err.value).startswith("inline-source: map.bounds: ")


def test_missing_file_and_directory():
    with pytest.raises(ScenarioError, match="no such file"):
        load(DATA / "does-not-exist.yaml")
    with pytest.raises(ScenarioError, match="is a directory"):
        load(DATA)


# --- bad files ---------------------------------------------------------------------------------------------------

def test_every_bad_file_has_an_expectation():
    on_disk = {p.stem for p in (DATA / "bad").glob("*.yaml")}
    assert on_disk == set(BAD)


@pytest.mark.parametrize("stem", sorted(BAD))
def test_bad_file_is_rejected_naming_file_and_key(stem):
    key, fragment, _ = BAD[stem]
    path = DATA / "bad" / f"{stem}.yaml"
    with pytest.raises(ScenarioError) as err:
        load(path)
    e = err.value
    msg = str(e)
    assert e.source == str(path) and msg.startswith(f"{path}: ")
    assert e.key == key
    if key:
        assert msg.startswith(f"{path}: {key}: ")
    assert fragment in msg
    assert "\n" not in msg  # one line, as the CLI prints it


@pytest.mark.parametrize("stem", sorted(s for s, (_, _, schema_sees) in BAD.items() if schema_sees))
def test_schema_rejects_the_structural_mistakes_too(stem):
    data = yaml.safe_load((DATA / "bad" / f"{stem}.yaml").read_text(encoding="utf-8"))
    assert list(_validator().iter_errors(data)), f"the schema accepts {stem}.yaml"


def test_minimal_file_is_valid_for_reader_and_schema():
    data = yaml.safe_load((DATA / "minimal.yaml").read_text(encoding="utf-8"))
    _validator().validate(data)
    load(DATA / "minimal.yaml")


# --- the JSON Schema on the shipped scenarios --------------------------------------------------------------------

def test_schema_is_a_valid_draft_2020_12_schema():
    jsonschema.Draft202012Validator.check_schema(SCHEMA)
    assert SCHEMA["$schema"] == "https://json-schema.org/draft/2020-12/schema"


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_schema_validates_resolved_and_written_scenarios(path):
    v = _validator()
    v.validate(to_dict(load(path)))
    v.validate(yaml.safe_load(path.read_text(encoding="utf-8")))


def test_moving_obstacles_are_read_with_their_delay_and_default_names():
    data = yaml.safe_load((DATA / "minimal.yaml").read_text(encoding="utf-8"))
    data["map"]["moving"] = [{"box": [0.5, 0.6], "trajectory": [[0, -10, 8, 0], [10, 10, 8, 90]], "delay": 2.5},
                             {"name": "car", "polygon": [[0, 0], [2, 0], [2, 1]], "trajectory": [[0, 0, -8, 0]]}]
    walker, car = parse(data).world.moving
    assert (walker.name, car.name) == ("moving 0", "car")
    np.testing.assert_allclose(walker.t, [2.5, 12.5])
    np.testing.assert_allclose(walker.pose_at(7.5), [0.0, 8.0, math.pi / 4])
    assert len(car.outline) == 3


def test_a_key_with_a_newline_is_named_on_one_line():
    # Found by the fuzz test: an unknown key "\n0\n" split the message over three lines.
    from stack.scenario import ScenarioError, load, parse, to_dict

    doc = to_dict(load(ROOT / "scenarios" / "parallel.yaml"))
    doc["controller"]["\n0\n"] = 1
    with pytest.raises(ScenarioError) as e:
        parse(doc, "odd.yaml", "odd")
    text = str(e.value)
    assert len(text.splitlines()) == 1 and "controller.\\n0\\n" in text, text


def test_vehicle_preset_with_explicit_keys_over_it():
    from stack.core.rigs import PRESETS
    base = {"map": {"bounds": [-30, -10, 30, 20]}, "start": {"x": 10.0, "y": 5.0}, "goal": {"x": -10.0, "y": 5.0}}
    sc = parse({**base, "vehicle": {"preset": "pickup_gooseneck"}})
    assert sc.vehicle == PRESETS["pickup_gooseneck"].vehicle
    sc = parse({**base, "vehicle": {"preset": "suv_caravan", "trailer_wheelbase": 4.6, "max_steer_deg": 35}})
    assert sc.vehicle.trailer_wheelbase == 4.6 and sc.vehicle.max_steer == pytest.approx(math.radians(35))
    assert sc.vehicle.wheelbase == PRESETS["suv_caravan"].vehicle.wheelbase
    assert_same_scenario(parse(to_dict(sc)).vehicle, sc.vehicle)  # the resolved file spells every key out
    with pytest.raises(ScenarioError, match=r"vehicle\.preset: unknown rig preset 'suv_carvan' \(did you mean "
                                            r"'suv_caravan'\?\); known: compact_utility, suv_caravan"):
        parse({**base, "vehicle": {"preset": "suv_carvan"}})
    with pytest.raises(ScenarioError, match=r"vehicle\.prest: unknown key \(did you mean 'preset'\?\)"):
        parse({**base, "vehicle": {"prest": "suv_caravan"}})


def test_a_coupling_over_the_car_is_read_and_its_body_must_clear_the_bumper():
    base = {"map": {"bounds": [-30, -10, 30, 20]}, "start": {"x": 10.0, "y": 5.0}, "goal": {"x": -10.0, "y": 5.0}}
    for offset in (0.0, -0.3):
        sc = parse({**base, "vehicle": {"hitch_offset": offset, "trailer_front": 1.0}})
        assert sc.vehicle.hitch_offset == offset
    with pytest.raises(ScenarioError, match=r"vehicle\.trailer_front: the trailer body would overlap the car"):
        parse({**base, "vehicle": {"hitch_offset": -0.3}})  # 2.0 m of trailer front reaches the bumper
    with pytest.raises(ScenarioError, match=r"vehicle\.hitch_offset: a coupling ahead of the rear axle"):
        parse({**base, "vehicle": {"hitch_offset": -3.0, "trailer_wheelbase": 8.0}})


@pytest.mark.parametrize("key,where", [("measurement_noise_position", "sensors.car_pose.position_noise"),
                                       ("measurement_noise_yaw_deg", "sensors.car_pose.yaw_noise_deg")])
def test_a_moved_measurement_noise_key_names_its_new_place(key, where):
    data = yaml.safe_load((DATA / "minimal.yaml").read_text())
    data["disturbances"] = {key: 0.02}
    with pytest.raises(ScenarioError) as err:
        parse(data, "mem.yaml")
    assert err.value.key == f"disturbances.{key}" and where in err.value.message


def test_the_sensors_are_read_in_file_units():
    data = yaml.safe_load((DATA / "minimal.yaml").read_text())
    data["sensors"] = {"car_pose": {"position_noise": 0.02, "yaw_noise_deg": 0.1},
                       "hitch_angle": {"noise_deg": 0.5, "bias_deg": -0.4}}
    s = parse(data, "mem.yaml").sensors
    assert (s.car_pose.position_noise, s.car_pose.yaw_noise) == (0.02, pytest.approx(math.radians(0.1)))
    assert (s.hitch_angle.noise, s.hitch_angle.bias) == (pytest.approx(math.radians(0.5)),
                                                        pytest.approx(math.radians(-0.4)))
