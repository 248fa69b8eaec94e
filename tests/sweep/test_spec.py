"""Sweep files: the shipped ones, how axes expand, what a run key depends on, and every kind of bad file (exit 2)."""

from __future__ import annotations

import math
import signal
import textwrap
from pathlib import Path

import pytest

from stack.scenario import load, parse
from stack.sweep import cli
from stack.sweep.expand import expand, run_key, split_path
from stack.sweep.spec import SweepError, load_sweep

ROOT = Path(__file__).resolve().parents[2]
DATA = Path(__file__).resolve().parent / "data"
SHIPPED = sorted((ROOT / "scenarios" / "sweeps").glob("*.yaml"))


@pytest.fixture
def keep_sigterm():
    # main() installs a SIGTERM handler; put the test process's own back afterwards.
    old = signal.getsignal(signal.SIGTERM)
    yield
    signal.signal(signal.SIGTERM, old)


def sweep_file(tmp_path: Path, body: str, name: str = "sweep.yaml") -> Path:
    """A sweep file in tmp_path whose scenario is the test scenario (copied beside it)."""
    (tmp_path / "straight.yaml").write_text((DATA / "straight.yaml").read_text(encoding="utf-8"), encoding="utf-8")
    path = tmp_path / name
    path.write_text(textwrap.dedent(body), encoding="utf-8")
    return path


def runs_of(tmp_path: Path, body: str):
    spec = load_sweep(sweep_file(tmp_path, body))
    return spec, expand(spec, load(spec.scenario))


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_sweeps_expand_to_their_declared_runs(path):
    spec = load_sweep(path)
    runs = expand(spec, load(spec.scenario))
    assert spec.runs == len(runs)
    assert len({r.key for r in runs}) == len(runs)


def test_shipped_sweeps_cover_every_scenario_and_the_montecarlo():
    bases = {load_sweep(p).scenario.name for p in SHIPPED}
    assert bases == {p.name for p in (ROOT / "scenarios").glob("*.yaml")}
    mc = load_sweep(ROOT / "scenarios" / "sweeps" / "parallel_montecarlo.yaml")
    runs = expand(mc, load(mc.scenario))
    assert mc.scenario.name == "parallel.yaml"
    assert sorted(r.seed for r in runs) == list(range(200))
    assert len({r.scenario for r in runs}) == 1  # only the seed varies


def test_start_grids_contain_the_benchmark_grids():
    grids = {  # bench/planner.py GRIDS
        "perpendicular": [(x, y, yaw) for x in (8.0, 11.0, 14.0, 17.0) for y, yaw in ((3.5, 0.0), (5.0, 5.0), (6.5, -5.0))],
        "parallel": [(x, y, yaw) for x in (12.0, 15.0, 18.0, 21.0) for y, yaw in ((4.2, 0.0), (5.0, 5.0), (5.8, -5.0))],
    }
    for name, grid in grids.items():
        spec = load_sweep(ROOT / "scenarios" / "sweeps" / f"{name}_start_grid.yaml")
        starts = {(p["start.x"], p["start.y"], p["start.yaw_deg"]) for p in (dict(r.params) for r in expand(spec, load(spec.scenario)))}
        assert set(grid) <= starts


def test_product_varies_the_first_axis_slowest(tmp_path):
    _, runs = runs_of(tmp_path, """
        scenario: straight.yaml
        axes:
          start.x: [5, 6]
          seed: [3, 4, 5]
    """)
    assert [dict(r.params)["start.x"] for r in runs] == [5.0] * 3 + [6.0] * 3
    assert [r.seed for r in runs] == [3, 4, 5] * 2
    assert [r.index for r in runs] == list(range(6))


def test_zip_pairs_the_axes_and_compound_axes_set_paths_together(tmp_path):
    _, runs = runs_of(tmp_path, """
        scenario: straight.yaml
        combine: zip
        axes:
          "start.y, start.yaw_deg": [[0.0, 0], [0.2, 2], [-0.2, -2]]
          seed: {range: [10, 13]}
    """)
    got = [(dict(r.params)["start.y"], dict(r.params)["start.yaw_deg"], r.seed) for r in runs]
    assert got == [(0.0, 0.0, 10), (0.2, 2.0, 11), (-0.2, -2.0, 12)]
    sc = parse(runs[1].scenario_dict())
    assert sc.start.y == 0.2 and math.isclose(sc.start.yaw, math.radians(2.0))


def test_linspace_and_range_values(tmp_path):
    _, runs = runs_of(tmp_path, """
        scenario: straight.yaml
        axes:
          start.x: {linspace: [4.2, 5.8, 3]}
          seed: {range: [0, 6, 3]}
    """)
    assert sorted({dict(r.params)["start.x"] for r in runs}) == [4.2, 5.0, 5.8]
    assert sorted({r.seed for r in runs}) == [0, 3]


def test_random_axes_are_reproducible_within_bounds_and_independent_of_other_axes(tmp_path):
    body = """
        scenario: straight.yaml
        sample_seed: 7
        combine: zip
        axes:
          start.x: {uniform: [4.5, 6.5], samples: 5}
    """
    _, a = runs_of(tmp_path, body)
    _, b = runs_of(tmp_path, body)
    _, c = runs_of(tmp_path, body + "      seed: [0, 1, 2, 3, 4]\n")
    _, d = runs_of(tmp_path, body.replace("sample_seed: 7", "sample_seed: 8"))
    xs = [dict(r.params)["start.x"] for r in a]
    assert xs == [dict(r.params)["start.x"] for r in b]
    assert xs == [dict(r.params)["start.x"] for r in c]
    assert xs != [dict(r.params)["start.x"] for r in d]
    assert all(4.5 <= x <= 6.5 for x in xs) and len(set(xs)) == 5


def test_overrides_and_axes_reach_the_parsed_scenario(tmp_path):
    _, runs = runs_of(tmp_path, """
        scenario: straight.yaml
        overrides:
          sim.settle_time: 1.5
          seed: 9
        axes:
          controller.horizon: [8, 12]
          disturbances.steer_bias_deg: [0.5]
          map.obstacles[0].box: [[-3, 3.2, 2, 1, 10]]
    """)
    scs = [parse(r.scenario_dict()) for r in runs]
    assert [sc.controller.horizon for sc in scs] == [8, 12]
    assert all(sc.sim.settle_time == 1.5 for sc in scs)
    assert all(math.isclose(sc.disturbances.steer_bias, math.radians(0.5)) for sc in scs)
    assert scs[0].map.obstacles[0].values == (-3.0, 3.2, 2.0, 1.0, 10.0)
    assert [r.seed for r in runs] == [9, 9]


def test_run_key_names_the_run_not_how_it_was_written(tmp_path):
    _, ints = runs_of(tmp_path, "scenario: straight.yaml\naxes: {start.x: [5, 6], seed: [1]}\n")
    _, floats = runs_of(tmp_path, "scenario: straight.yaml\naxes: {seed: [1], start.x: [5.0, 6.0]}\n")
    _, other_seed = runs_of(tmp_path, "scenario: straight.yaml\naxes: {start.x: [5, 6], seed: [2]}\n")
    assert [r.key for r in ints] == [r.key for r in floats]
    assert not {r.key for r in ints} & {r.key for r in other_seed}
    d = ints[0].scenario_dict()
    assert run_key(d, 1) == ints[0].key
    d["controller"]["horizon"] += 1
    assert run_key(d, 1) != ints[0].key


def test_split_path():
    assert split_path("map.obstacles[0].box") == ["map", "obstacles", 0, "box"]
    assert split_path("start.yaw_deg") == ["start", "yaw_deg"]


# Bad sweep files: the YAML body, the key the message must name ("" for file-level errors) and a fragment.
BAD = {
    "unknown_top_key": ("scenario: straight.yaml\naxis: {seed: [0]}\n", "axis", "did you mean 'axes'?"),
    "no_scenario": ("axes: {seed: [0]}\n", "scenario", "is required"),
    "missing_scenario_file": ("scenario: nowhere.yaml\n", "scenario", "no such file"),
    "unknown_scenario_key": ("scenario: straight.yaml\naxes: {start.z: [1]}\n", "axes.start.z",
                             "unknown scenario key 'z' in 'start'; allowed: x, y, yaw_deg, hitch_deg"),
    "unknown_section": ("scenario: straight.yaml\naxes: {controler.horizon: [8]}\n", "axes.controler.horizon",
                        "did you mean 'controller'?"),
    "wrong_value_type": ("scenario: straight.yaml\naxes: {controller.horizon: [ten]}\n", "axes.controller.horizon",
                         "expected an integer, got 'ten'"),
    "value_out_of_range": ("scenario: straight.yaml\naxes: {controller.horizon: [1]}\n", "axes.controller.horizon",
                           "must be >= 2"),
    "start_in_collision": ("scenario: straight.yaml\naxes: {start.x: [-3], start.y: [3.5]}\n", "axes.start.x",
                           "footprint overlaps an obstacle"),
    "runs_mismatch": ("scenario: straight.yaml\nruns: 5\naxes: {start.x: [5, 6], seed: [0, 1]}\n", "runs",
                      "declares 5 runs but its axes make 4 (2 x 2)"),
    "zip_lengths": ("scenario: straight.yaml\ncombine: zip\naxes: {start.x: [5, 6], seed: [0]}\n", "axes.seed",
                    "with combine: zip every axis needs the same number"),
    "bad_combine": ("scenario: straight.yaml\ncombine: cross\n", "combine", "expected one of product, zip"),
    "bad_linspace": ("scenario: straight.yaml\naxes: {start.x: {linspace: [4, 6]}}\n", "axes.start.x.linspace",
                     "expected a list of 3 numbers"),
    "random_without_samples": ("scenario: straight.yaml\naxes: {start.x: {uniform: [4, 6]}}\n",
                               "axes.start.x.samples", "is required"),
    "unknown_spec_kind": ("scenario: straight.yaml\naxes: {start.x: {linspce: [4, 6, 3]}}\n",
                          "axes.start.x.linspce", "did you mean 'linspace'?"),
    "negative_seed": ("scenario: straight.yaml\naxes: {seed: [-1]}\n", "axes.seed[0]", "seeds must be integers >= 0"),
    "random_seed": ("scenario: straight.yaml\naxes: {seed: {uniform: [0, 9], samples: 3}}\n", "axes.seed",
                    "the seed cannot be random"),
    "set_twice": ("scenario: straight.yaml\noverrides: {start.x: 5}\naxes: {start.x: [6]}\n", "axes.start.x",
                  "which overrides.start.x already sets"),
    "empty_axis": ("scenario: straight.yaml\naxes: {start.x: []}\n", "axes.start.x", "needs at least one value"),
    "duplicate_runs": ("scenario: straight.yaml\naxes: {start.x: [5, 5.0]}\n", "axes", "are the same run"),
    "bad_path": ("scenario: straight.yaml\naxes: {start..x: [5]}\n", "axes.start..x", "is not a key path"),
    "compound_arity": ("scenario: straight.yaml\naxes: {'start.x, start.y': [[5]]}\n", "axes.start.x, start.y[0]",
                       "expected a list of 2 values"),
    "override_unknown": ("scenario: straight.yaml\noverrides: {sim.settle: 1}\n", "overrides.sim.settle",
                         "unknown scenario key 'settle' in 'sim' (did you mean 'settle_time'?)"),
    "index_out_of_range": ("scenario: straight.yaml\naxes: {'map.obstacles[3].box': [[0, 0, 1, 1, 0]]}\n",
                           "axes.map.obstacles[3].box", "'map.obstacles' has 1 entries"),
    "not_yaml": ("scenario: straight.yaml\naxes: {seed: [0\n", "", "is not valid YAML"),
    "alias": ("scenario: straight.yaml\noverrides: {sim.settle_time: &a 1, sim.substeps: *a}\n", "",
              "aliases"),
    "wrong_version": ("version: 2\nscenario: straight.yaml\n", "version", "reads sweep format 1"),
}


@pytest.mark.parametrize("case", sorted(BAD), ids=sorted(BAD))
def test_bad_sweep_exits_2_naming_file_and_key(case, tmp_path, capsys, keep_sigterm):
    body, key, fragment = BAD[case]
    path = sweep_file(tmp_path, body, f"{case}.yaml")
    assert cli.main([str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: {key}: " if key else f"error: {path}: "), err
    assert fragment in err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()  # nothing is created before the sweep is known to be valid


def test_bad_base_scenario_names_the_scenario_file(tmp_path, capsys, keep_sigterm):
    path = sweep_file(tmp_path, "scenario: straight.yaml\n")
    (tmp_path / "straight.yaml").write_text("map: {bounds: [0, 0, 10, 10]}\nstart: {x: 1}\ngoal: {x: 2}\nstart_: 1\n")
    assert cli.main([str(path)]) == 2
    assert f"{tmp_path / 'straight.yaml'}: start_: unknown key" in capsys.readouterr().err


@pytest.mark.parametrize("args, fragment", [
    (["--workers", "0"], "--workers must be >= 1"),
    (["--dask-local", "--scheduler", "tcp://127.0.0.1:1"], "not allowed with argument"),
    (["--resume", "--out", "{tmp}/none"], "nothing to resume"),
    (["--scheduler", "tcp://127.0.0.1:8786", "--workers", "2"], "--workers does not apply to --scheduler"),
])
def test_bad_command_lines_exit_2(args, fragment, tmp_path, capsys, keep_sigterm):
    path = sweep_file(tmp_path, "scenario: straight.yaml\n")
    assert cli.main([str(path)] + [a.replace("{tmp}", str(tmp_path)) for a in args]) == 2
    assert fragment in capsys.readouterr().err


def test_out_folder_must_be_new_unless_resuming(tmp_path, capsys, keep_sigterm):
    path = sweep_file(tmp_path, "scenario: straight.yaml\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / "something").write_text("x")
    assert cli.main([str(path), "--out", str(out)]) == 2
    assert "exists and is not an empty folder" in capsys.readouterr().err


def test_sweep_error_is_a_scenario_error_with_the_same_shape():
    e = SweepError("s.yaml", "axes.seed", "bad")
    assert str(e) == "s.yaml: axes.seed: bad" and e.key == "axes.seed"


def test_a_preset_axis_swaps_the_rig_and_its_scaled_defaults(tmp_path):
    """vehicle.preset replaces the rig; the keys the base left at its defaults scale for each new rig, the rest stay."""
    spec, runs = runs_of(tmp_path, """
        scenario: straight.yaml
        overrides:
          map.bounds: [-30, -12, 40, 12]
          planner.yaw_resolution_deg: 4.0
        axes:
          vehicle.preset: [compact_utility, tractor_semitrailer_eu]
    """)
    car, semi = (parse(r.scenario_dict()) for r in runs)
    assert [dict(r.params)["vehicle.preset"] for r in runs] == ["compact_utility", "tractor_semitrailer_eu"]
    assert not car.vehicle.fifth_wheel and semi.vehicle.fifth_wheel and semi.vehicle.trailer_wheelbase == 7.7
    assert car.planner.step_length == 1.0 and semi.planner.step_length > 1.7  # the semitrailer's own defaults
    assert car.planner.yaw_resolution == semi.planner.yaw_resolution == math.radians(4.0)  # set: kept for both
    with pytest.raises(SweepError, match="axes.vehicle.preset"):
        runs_of(tmp_path, "scenario: straight.yaml\naxes: {vehicle.preset: [no_such_rig]}\n")
