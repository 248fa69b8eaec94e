"""``stack-run``: the run folder's plan outputs, the resolved scenario's re-run, and the exit codes.

The command also simulates closed-loop runs and writes their files; these tests look at the plan part only and
accept any extra files.
"""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stack import cli
from stack.core.kinematics import trailer_axle
from stack.scenario import load

ROOT = Path(__file__).resolve().parents[1]
BAD = Path(__file__).resolve().parent / "data" / "bad"
PLAN_HEADER = "t,x_r,y_r,psi1,psi2,x_t,y_t,v_r,delta_f,steer"
PLAN_KEYS = {"found", "planning_time_s", "expansions", "length_m", "goal_position_error_m", "goal_yaw_error_deg"}


def stack_run(*args, cwd=None) -> subprocess.CompletedProcess:
    # Through the interpreter running the tests, so it works with or without the console script on PATH.
    return subprocess.run([sys.executable, "-m", "stack.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd or ROOT, timeout=600)


def read_plan(path: Path):
    lines = path.read_text(encoding="utf-8").splitlines()
    return lines[0], np.loadtxt(lines[1:], delimiter=",", ndmin=2)


@pytest.fixture(scope="module")
def perpendicular_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "perpendicular"
    proc = stack_run(ROOT / "scenarios" / "perpendicular.yaml", "--out", out)
    return proc, out


@pytest.fixture
def keep_sigterm():
    # main() installs a SIGTERM handler; put the test process's own back afterwards.
    old = signal.getsignal(signal.SIGTERM)
    yield
    signal.signal(signal.SIGTERM, old)


def test_cli_module_is_runnable():
    assert 'if __name__ == "__main__":' in (ROOT / "stack" / "cli.py").read_text(encoding="utf-8")


def test_run_succeeds_and_says_where(perpendicular_run):
    proc, out = perpendicular_run
    assert proc.returncode == 0, proc.stderr
    assert str(out) in proc.stdout
    for name in ("scenario.resolved.yaml", "plan.csv", "metrics.json", "summary.png"):
        assert (out / name).is_file(), name


def test_plan_csv(perpendicular_run):
    _, out = perpendicular_run
    header, rows = read_plan(out / "plan.csv")
    assert header == PLAN_HEADER
    sc = load(ROOT / "scenarios" / "perpendicular.yaml")
    t, x, xt, u = rows[:, 0], rows[:, 1:5], rows[:, 5:7], rows[:, 7:9]
    assert t[0] == 0.0 and np.all(np.diff(t) > 0) and np.max(np.diff(t)) <= 0.1 + 1e-9
    np.testing.assert_allclose(x[0], sc.start_state(), atol=1e-8)
    np.testing.assert_allclose(xt, trailer_axle(x, sc.vehicle), atol=1e-6)  # the trailer columns are consistent
    assert u[-1, 0] == 0.0  # row k's inputs hold until t_k+1; the last row is at rest
    assert np.all(np.abs(u[:, 1]) <= sc.vehicle.max_steer + 1e-9)
    # SI units and radians: the goal yaw of 90 deg appears as pi/2 in the last row's trailer yaw.
    assert abs(x[-1, 3] - math.pi / 2) <= sc.goal.tolerance.yaw


def test_metrics_json_plan_object(perpendicular_run):
    _, out = perpendicular_run
    metrics = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    plan = metrics["plan"]
    assert PLAN_KEYS <= set(plan)
    assert plan["found"] is True
    assert isinstance(plan["expansions"], int) and plan["expansions"] >= 1
    assert plan["planning_time_s"] > 0.0
    sc = load(ROOT / "scenarios" / "perpendicular.yaml")
    assert 0.0 <= plan["goal_position_error_m"] <= sc.goal.tolerance.position
    assert 0.0 <= plan["goal_yaw_error_deg"] <= math.degrees(sc.goal.tolerance.yaw)
    # The length is the trailer axle's path length, as plan.csv shows it.
    _, rows = read_plan(out / "plan.csv")
    assert plan["length_m"] == pytest.approx(np.sum(np.hypot(*np.diff(rows[:, 5:7], axis=0).T)), rel=1e-6)


def test_summary_png(perpendicular_run):
    _, out = perpendicular_run
    data = (out / "summary.png").read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    import matplotlib.image as mpimg

    img = mpimg.imread(out / "summary.png")
    assert img.shape[0] >= 300 and img.shape[1] >= 300
    assert img[..., :3].std() > 0.05  # a drawing, not a blank canvas


def test_resolved_scenario_reruns_as_is(perpendicular_run, tmp_path):
    _, out = perpendicular_run
    resolved = out / "scenario.resolved.yaml"
    assert load(resolved).name == "perpendicular"
    proc = stack_run(resolved, "--out", tmp_path / "again")
    assert proc.returncode == 0, proc.stderr
    # The resolved file is a fixed point, and the plan comes out the same.
    assert (tmp_path / "again" / "scenario.resolved.yaml").read_text() == resolved.read_text()
    h1, a = read_plan(out / "plan.csv")
    h2, b = read_plan(tmp_path / "again" / "plan.csv")
    assert h1 == h2 and a.shape == b.shape
    np.testing.assert_allclose(b[:, 1:], a[:, 1:], atol=1e-6)


def test_bad_scenario_exits_2_with_one_line_naming_file_and_key(tmp_path):
    path = BAD / "negative_length.yaml"
    proc = stack_run(path, "--out", tmp_path / "never")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert str(path) in lines[0] and "vehicle.trailer_wheelbase" in lines[0] and "must be > 0" in lines[0]
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "never").exists()  # nothing is created for a scenario that does not load


@pytest.mark.parametrize("path", sorted(BAD.glob("*.yaml")), ids=lambda p: p.stem)
def test_every_bad_scenario_exits_2(path, tmp_path, capsys, keep_sigterm):
    code = cli.main([str(path), "--out", str(tmp_path / "never")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("error: ") and err.count("\n") == 1
    assert str(path) in err
    assert not (tmp_path / "never").exists()


def test_missing_scenario_file_exits_2(tmp_path, capsys, keep_sigterm):
    assert cli.main([str(tmp_path / "nope.yaml")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_no_plan_exits_3_with_metrics(tmp_path):
    # The perpendicular layout with a budget of five expansions: the planner gives up quickly.
    text = (ROOT / "scenarios" / "perpendicular.yaml").read_text(encoding="utf-8")
    text = "\n".join(line for line in text.splitlines() if not line.startswith("planner:"))
    scenario = tmp_path / "tiny_budget.yaml"
    scenario.write_text(text + "\nplanner: {algorithm: paper, max_expansions: 5}\n", encoding="utf-8")
    proc = stack_run(scenario, "--out", tmp_path / "run")
    assert proc.returncode == 3, proc.stderr
    assert "no plan" in proc.stderr
    plan = json.loads((tmp_path / "run" / "metrics.json").read_text(encoding="utf-8"))["plan"]
    assert plan["found"] is False and plan["expansions"] == 5
    assert (tmp_path / "run" / "scenario.resolved.yaml").is_file()


def test_out_must_be_new_or_empty(tmp_path, capsys, keep_sigterm):
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "something").write_text("x")
    assert cli.main([str(ROOT / "scenarios" / "perpendicular.yaml"), "--out", str(busy)]) == 2
    assert "not an empty folder" in capsys.readouterr().err
    assert sorted(p.name for p in busy.iterdir()) == ["something"]


def test_a_tracker_that_gives_up_ends_the_run_as_controller_failure_and_strict_exits_4(tmp_path):
    # One IPOPT iteration per step never converges; after two failed solves in a row the tracker stops the rig.
    text = (ROOT / "tests" / "data" / "minimal.yaml").read_text(encoding="utf-8")
    scenario = tmp_path / "hopeless_solver.yaml"
    scenario.write_text(text + "controller: {max_iter: 1, max_consecutive_failures: 2}\n", encoding="utf-8")
    proc = stack_run(scenario, "--out", tmp_path / "run", "--strict")
    assert proc.returncode == 4, proc.stderr
    closed = json.loads((tmp_path / "run" / "metrics.json").read_text(encoding="utf-8"))["runs"]["closed_loop"]
    assert closed["outcome"] == "controller_failure"
    assert closed["ticks"] == 2 and closed["solver_failures"] == 2


def test_the_summary_says_what_the_observer_made_of_the_geometry(perpendicular_run):
    proc, out = perpendicular_run
    geometry = json.loads((out / "metrics.json").read_text())["geometry"]
    line = next(line for line in proc.stdout.splitlines() if line.startswith("geometry estimate:"))
    assert f"{geometry['estimated']['axle_distance_m']:.3f} +- {geometry['sigma']['axle_distance_m']:.3f} m" in line
    assert f"simulated {geometry['simulated']['axle_distance_m']:.3f}" in line
