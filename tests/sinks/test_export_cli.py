"""stack-metrics: metrics recomputed from the MCAP log alone agree with the in-memory runs and with metrics.json."""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pytest

from stack.core.goal import goal_errors
from stack.export_cli import main
from stack.metrics import result_metrics
from stack.sinks.files import write_json
from stack.sinks.mcap_sink import McapSink


def metrics_json(session) -> dict:
    """metrics.json as the pipeline writes it: result_metrics of the in-memory RunResults."""
    ctx = session.context
    return {"scenario": ctx.scenario_name, "runs": {label: result_metrics(r, ctx.goal, ctx.vehicle)
                                                    for label, r in session.results.items()}}


def write_run(folder, session, drive) -> None:
    folder.mkdir(parents=True)
    drive([McapSink(folder / "recording.mcap")], session)
    write_json(folder / "metrics.json", metrics_json(session))


@pytest.fixture(scope="module")
def logs(tmp_path_factory, make_session, drive):
    base = tmp_path_factory.mktemp("logs")
    sessions = {"a": make_session(seed=3), "b": make_session(seed=4, ticks={"open_loop": 25, "closed_loop": 30})}
    for name, s in sessions.items():
        write_run(base / "synthetic" / name, s, drive)
    return base, sessions


def run_cli(capsys, *args) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_json_rows_match_an_independent_computation(logs, capsys):
    base, sessions = logs
    code, out, err = run_cli(capsys, str(base / "synthetic" / "a"), "--json")
    assert code == 0, err
    rows = {r["run"]: r for r in json.loads(out)}
    s = sessions["a"]
    for label, res in s.results.items():
        row = rows[label]
        assert (row["ticks"], row["outcome"], row["seed"]) == (len(res.t), res.outcome, 3)
        assert math.isclose(row["rms_cross_track_m"], float(np.sqrt(np.mean(res.e_ct**2))), rel_tol=1e-12)
        assert math.isclose(row["max_yaw_error_deg"], float(np.degrees(np.abs(res.e_yaw).max())), rel_tol=1e-12)
        pos, _ = goal_errors(res.x[-1], s.context.goal, s.context.vehicle)
        assert math.isclose(row["final_position_error_m"], float(pos), rel_tol=1e-12)
        assert math.isclose(row["min_clearance_m"], float(res.clearance.min()), rel_tol=1e-12)
        assert row["solver_failures"] == int(res.failed.sum())
        if label == "closed_loop":  # open-loop replay does not solve anything
            assert math.isclose(row["solve_time_ms"]["p95"], float(np.percentile(res.solve_ms, 95)), rel_tol=1e-12)
    assert rows["closed_loop"]["solver_failures"] > 0  # the synthetic solver fails every 7th tick


def test_check_agrees_with_metrics_json(logs, capsys):
    base, _ = logs
    code, out, err = run_cli(capsys, str(base), "--check")
    assert code == 0, err
    assert "mismatch" not in err


def test_check_falls_back_to_the_metrics_in_the_log(logs, tmp_path, capsys, drive):
    _, sessions = logs
    path = tmp_path / "recording.mcap"
    drive([McapSink(path)], sessions["b"])
    code, _, err = run_cli(capsys, str(path), "--check")
    assert code == 0, err
    assert "nothing recorded" not in err


def test_check_reports_a_disagreement(logs, tmp_path, capsys, drive):
    base, sessions = logs
    folder = tmp_path / "run"
    write_run(folder, sessions["a"], drive)
    mj = json.loads((folder / "metrics.json").read_text())
    mj["runs"]["closed_loop"]["rms_cross_track_m"] += 1e-3
    write_json(folder / "metrics.json", mj)
    code, _, err = run_cli(capsys, str(folder / "recording.mcap"), "--check")
    assert code == 1
    assert "closed_loop" in err and "rms_cross_track_m" in err and "open_loop" not in err


def test_csv_has_one_row_per_run_and_controller_of_every_log_in_a_folder(logs, tmp_path, capsys):
    base, sessions = logs
    out_file = tmp_path / "metrics.csv"
    code, out, err = run_cli(capsys, str(base), "--csv", str(out_file))
    assert code == 0 and out == "", err
    rows = list(csv.DictReader(io.StringIO(out_file.read_text())))
    assert sorted((r["path"].split("/")[-2], r["run"], r["ticks"]) for r in rows) == [
        ("a", "closed_loop", "33"), ("a", "open_loop", "40"), ("b", "closed_loop", "30"), ("b", "open_loop", "25")]
    assert {"solve_time_ms_median", "solve_time_ms_p95", "solve_time_ms_max", "rms_cross_track_m",
            "collision", "jackknife"} <= set(rows[0])
    want = metrics_json(sessions["b"])["runs"]["open_loop"]["rms_cross_track_m"]
    got = next(r for r in rows if r["path"].endswith("b/recording.mcap") and r["run"] == "open_loop")
    assert math.isclose(float(got["rms_cross_track_m"]), want, rel_tol=1e-12)


def test_csv_goes_to_stdout_by_default(logs, capsys):
    base, _ = logs
    code, out, _ = run_cli(capsys, str(base / "synthetic" / "b" / "recording.mcap"))
    assert code == 0
    assert out.splitlines()[0].startswith("path,scenario,seed,run,outcome,ticks,")
    assert len(out.splitlines()) == 3


def test_bad_paths_fail_with_exit_2(logs, tmp_path, capsys):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file")
    code, _, err = run_cli(capsys, str(tmp_path / "missing"), str(junk))
    assert code == 2
    assert "missing" in err and "junk.mcap" in err
