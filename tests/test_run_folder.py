"""The run folder: what a failed plan leaves behind, that no run overwrites another, and that runs repeat exactly,
whether the sinks run in a sink process or in the run's."""

from __future__ import annotations

import csv
import datetime as _dt
import json
import subprocess
import sys
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest
from mcap.reader import make_reader

from stack.run_folder import new_run_folder, run_into_folder
from stack.scenario import dump, load

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"
TIMING_KEYS = {"planning_time_s", "refine_time_s", "refine_build_s", "solve_time_ms"}
"""Wall-clock measurements: the only metrics allowed to differ between two runs of the same scenario and seed."""


def stack_run(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "stack.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=ROOT, timeout=600)


def without_timing(obj):
    if isinstance(obj, dict):
        return {k: without_timing(v) for k, v in obj.items() if k not in TIMING_KEYS}
    if isinstance(obj, list):
        return [without_timing(v) for v in obj]
    return obj


def test_an_unreachable_goal_fails_fast_and_leaves_a_complete_folder(tmp_path):
    scenario = DATA / "planning" / "walled_off.yaml"
    proc = stack_run(scenario, "--out", tmp_path / "run")
    assert proc.returncode == 3, proc.stderr
    assert "no plan: unreachable" in proc.stderr
    assert "Traceback" not in proc.stderr
    run = tmp_path / "run"
    plan = json.loads((run / "metrics.json").read_text(encoding="utf-8"))["plan"]
    assert plan["found"] is False and plan["reason"] == "unreachable"
    assert plan["planning_time_s"] <= load(scenario).planner.time_budget
    assert (run / "scenario.resolved.yaml").read_text(encoding="utf-8") == dump(load(scenario))
    assert (run / "summary.png").stat().st_size > 0 and not (run / "plan.csv").exists()
    with open(run / "recording.mcap", "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        topics = {ch.topic for _, ch, _ in reader.iter_messages()}
        meta = {m.name for m in reader.iter_metadata()}
    assert {"/plan/explored", "/map/occupancy"} <= topics, topics
    assert "metrics" in meta
    assert (run / "recording.rrd").stat().st_size > 0


def test_runs_started_in_the_same_second_get_their_own_folders(tmp_path):
    now = _dt.datetime(2026, 12, 16, 12, 0, 0)
    folders = [new_run_folder(tmp_path, "parallel", now) for _ in range(3)]
    assert [f.name for f in folders] == ["20261216-120000", "20261216-120000-1", "20261216-120000-2"]
    assert all(f.is_dir() and not any(f.iterdir()) for f in folders)


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """The same run twice: by stack-run, whose sinks are in a sink process, and with the sinks in this process."""
    base = tmp_path_factory.mktemp("determinism")
    proc = stack_run(ROOT / "scenarios" / "parallel.yaml", "--seed", 7, "--out", base / "a")
    assert proc.returncode == 0, proc.stderr
    (base / "b").mkdir()
    out = run_into_folder(base / "b", load(ROOT / "scenarios" / "parallel.yaml"), 7)
    assert out is not None and not out.interrupted
    return base / "a", base / "b"


def test_the_sinks_write_the_same_files_in_a_sink_process_as_in_the_run(two_runs):
    a, b = two_runs
    assert sorted(f.name for f in a.iterdir()) == sorted(f.name for f in b.iterdir())
    # The figure is drawn from the same data in both: pixel for pixel the same.
    assert np.array_equal(mpimg.imread(a / "summary.png"), mpimg.imread(b / "summary.png"))

    def counts(run):
        with open(run / "recording.mcap", "rb") as f:
            summary = make_reader(f, validate_crcs=True).get_summary()
        return {c.topic: summary.statistics.channel_message_counts[i] for i, c in summary.channels.items()}
    assert counts(a) == counts(b) and counts(a)["/closed_loop/state"] > 10


def test_the_same_scenario_and_seed_give_identical_metrics(two_runs):
    a, b = (json.loads((r / "metrics.json").read_text(encoding="utf-8")) for r in two_runs)
    assert a["seed"] == b["seed"] == 7
    assert without_timing(a) == without_timing(b)


@pytest.mark.parametrize("name", ["plan.csv", "open_loop.csv", "closed_loop.csv"])
def test_the_same_scenario_and_seed_give_identical_trajectories(two_runs, name):
    tables = []
    for run in two_runs:
        with open(run / name, newline="", encoding="utf-8") as f:
            tables.append([{k: v for k, v in row.items() if k != "solve_ms"} for row in csv.DictReader(f)])
    assert len(tables[0]) > 10
    assert tables[0] == tables[1]
