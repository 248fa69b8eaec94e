"""The calibration drive, its file and stack-calibrate."""

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from stack import calibrate
from stack.core.errors import ScenarioError
from stack.core.records import GeometryEstimate
from stack.core.rig import actual_vehicle
from stack.scenario import load

ROOT = Path(__file__).resolve().parents[1]
PARALLEL = ROOT / "scenarios" / "parallel.yaml"


@pytest.fixture(scope="module")
def scenario():
    return load(PARALLEL)


@pytest.mark.parametrize("seed", [0, 1])
def test_the_drive_finds_the_simulated_lengths_within_its_sigma(scenario, seed):
    """With the default disturbances and model error (hitch +5 cm, trailer wheelbase +3 cm, a 0.3 deg hitch sensor
    bias). Measured over ten seeds: L_H + L_T 0.9 cm RMS, each length 1.3-1.8 cm, every error within 2 sigma."""
    d = calibrate.drive(scenario, seed)
    cal, true = d.calibration.estimate, actual_vehicle(scenario.vehicle, scenario.disturbances.model_error)
    assert abs(cal.hitch_offset - true.hitch_offset) <= 2.5 * cal.hitch_offset_std
    assert abs(cal.trailer_wheelbase - true.trailer_wheelbase) <= 2.5 * cal.trailer_wheelbase_std
    assert abs(cal.hitch_bias - scenario.sensors.hitch_angle.bias) <= 2.5 * cal.hitch_bias_std
    assert abs(cal.hitch_offset + cal.trailer_wheelbase - true.hitch_offset - true.trailer_wheelbase) < 0.03
    assert cal.hitch_offset_std < 0.03 and cal.trailer_wheelbase_std < 0.03  # from the 5 cm prior
    drove = d.calibration
    assert 100.0 < drove.length < 200.0 and drove.duration == pytest.approx(drove.length / 1.5, rel=0.02)


def test_the_pattern_scales_with_the_rig_and_keeps_inside_the_actuator(scenario):
    v = scenario.vehicle
    long = dataclasses.replace(v, trailer_wheelbase=8.0)
    small, large = calibrate.pattern(v, 0.1), calibrate.pattern(long, 0.1)
    assert large.length > small.length
    for p in (small, large):
        steps = abs(p.u[1:, 1] - p.u[:-1, 1])
        assert steps.max() <= v.max_steer_rate * 0.1 + 1e-12 and abs(p.u[:, 1]).max() < v.max_steer
        assert (p.u[:, 0] > 0).all()  # forward only


def test_the_file_round_trips_and_starts_the_observer_there(tmp_path, scenario):
    cal = calibrate.Calibration(GeometryEstimate(1.2, 2.72, math.radians(0.25), 0.011, 0.012, math.radians(0.05), 0.009),
                                146.0, 97.0)
    path = tmp_path / "cal.yaml"
    path.write_text(yaml.safe_dump(calibrate.to_yaml_dict(cal, "parallel", 3)))
    back = calibrate.read(path)
    assert dataclasses.astuple(back.estimate) == pytest.approx(dataclasses.astuple(cal.estimate), abs=1e-5)
    assert (back.length, back.duration) == (146.0, 97.0)
    sc = calibrate.with_calibration(scenario, back)
    obs = sc.controller.observer
    assert sc.controller.estimate_bias and obs.estimate_geometry
    assert scenario.vehicle.hitch_offset + obs.initial_hitch_offset_error == pytest.approx(1.2)
    assert scenario.vehicle.trailer_wheelbase + obs.initial_trailer_wheelbase_error == pytest.approx(2.72)
    assert obs.initial_hitch_offset_std == pytest.approx(0.011)
    from stack.control.observer import ModelErrorObserver
    assert ModelErrorObserver(sc.vehicle, obs).geometry().axle_std == pytest.approx(0.009, abs=1e-5)  # its sum's
    assert obs.initial_hitch_bias == pytest.approx(cal.estimate.hitch_bias)
    assert sc.vehicle == scenario.vehicle  # the plan is still made for the scenario's vehicle


@pytest.mark.parametrize("text,key", [("vehicle: {hitch_offset: 1.2}\nsigma: {}\nhitch_bias_deg: 0.1\n",
                                       "vehicle.trailer_wheelbase"),
                                      ("vehicle: {hitch_offset: 1.2, trailer_wheelbase: 2.7}\n"
                                       "sigma: {hitch_offset: 0.0, trailer_wheelbase: 0.01, hitch_bias_deg: 0.1}\n"
                                       "hitch_bias_deg: 0.1\n", "sigma.hitch_offset"),
                                      ("[1, 2]\n", "")])
def test_a_bad_file_names_the_file_and_the_key(tmp_path, text, key):
    path = tmp_path / "cal.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as e:
        calibrate.read(path)
    assert e.value.source == str(path) and e.value.key == key


def test_stack_calibrate_writes_the_file_and_its_picture_and_stack_run_reads_it(tmp_path):
    out = tmp_path / "cal" / "rig.yaml"
    done = subprocess.run([sys.executable, "-m", "stack.calibrate_cli", str(PARALLEL), "--seed", "2", "--out",
                           str(out)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "drove " in done.stdout and " m in " in done.stdout
    assert out.with_suffix(".png").stat().st_size > 10_000 and out.with_suffix(".rrd").stat().st_size > 10_000
    cal = calibrate.read(out).estimate
    assert 1.1 < cal.hitch_offset < 1.3
    bad = subprocess.run([sys.executable, "-m", "stack.cli", str(PARALLEL), "--calibration", str(tmp_path / "none.yaml"),
                          "--out", str(tmp_path / "run")], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "none.yaml" in bad.stderr and "no such file" in bad.stderr


def test_a_scenarios_vehicle_calibration_starts_the_observer_there_relative_to_the_scenario_file(tmp_path, scenario):
    from stack.scenario import dump

    cal = calibrate.Calibration(GeometryEstimate(1.2, 2.72, math.radians(0.25), 0.011, 0.012, math.radians(0.05), 0.009))
    (tmp_path / "rig").mkdir()
    (tmp_path / "rig" / "cal.yaml").write_text(yaml.safe_dump(calibrate.to_yaml_dict(cal, "parallel", 3)))
    data = yaml.safe_load(PARALLEL.read_text())
    data["vehicle"] = {**(data.get("vehicle") or {}), "calibration": "rig/cal.yaml"}
    (tmp_path / "scenario.yaml").write_text(yaml.safe_dump(data))
    sc = load(tmp_path / "scenario.yaml")
    assert sc.controller == calibrate.with_calibration(scenario, cal).controller
    assert sc.vehicle == scenario.vehicle
    (tmp_path / "resolved.yaml").write_text(dump(sc))
    assert load(tmp_path / "resolved.yaml").controller == sc.controller  # the resolved file keeps it
    data["vehicle"]["calibration"] = "rig/missing.yaml"
    (tmp_path / "scenario.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(ScenarioError) as e:
        load(tmp_path / "scenario.yaml")
    assert "missing.yaml" in str(e.value) and "no such file" in str(e.value)
