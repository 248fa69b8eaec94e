"""What a sweep folder holds besides the records: report.md, its plots, and with --full-logs every run's folder."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader
from PIL import Image

from stack.sweep.cli import PLOTS
from stack.sweep.report import Rate
from stack.sweep.table import row

DATA = Path(__file__).resolve().parent / "data"
RERUN_CLI = str(Path(sys.executable).with_name("rerun"))


def test_report_has_the_success_table_of_the_results_and_valid_plots(pool_sweep, read_rows):
    folder, res = pool_sweep
    rows = read_rows(folder)
    n = len(rows)
    report = (folder / "report.md").read_text(encoding="utf-8")
    assert report.startswith("# Sweep small\n")
    assert f"- runs recorded: {n} of {n}\n" in report
    success = report[report.index("## Success"):report.index("## Tracking errors")]
    counts = {"plan found": sum(bool(r["plan.found"]) for r in rows),
              "open loop success": sum(bool(r["open_loop.success"]) for r in rows),
              "closed loop success": sum(bool(r["closed_loop.success"]) for r in rows)}
    for label, k in counts.items():
        assert f"| {label} | {Rate(k, n).text()} |" in success
        assert f"{label} {Rate(k, n).text()}" in res.out  # the command prints the same rates
    # The outcome table counts every run once per controller.
    outcome_rows = re.findall(r"^\| ([a-z ]+) \| (\d+) \| (\d+) \|$", success, re.M)
    assert outcome_rows and [sum(int(o[i]) for o in outcome_rows) for i in (1, 2)] == [n, n]
    assert ("success", str(counts["open loop success"]), str(counts["closed loop success"])) in outcome_rows
    for caption, file in PLOTS.items():
        assert f"![{caption}]({file})" in report
        with Image.open(folder / file) as im:
            assert im.format == "PNG" and im.width >= 400 and im.height >= 200
            im.verify()


def test_full_logs_write_every_run_folder_with_the_same_metrics(tmp_path, monkeypatch, pool_sweep, run_cli,
                                                              read_rows, comparable):
    (tmp_path / "straight.yaml").write_text((DATA / "straight.yaml").read_text(encoding="utf-8"), encoding="utf-8")
    sweep = tmp_path / "tiny.yaml"
    sweep.write_text("name: tiny\nscenario: straight.yaml\naxes: {seed: [0]}\n", encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    res = run_cli([sweep, "--workers", "1", "--full-logs", "--out", "out"])  # a relative --out
    assert res.rc == 0, res.err
    out = tmp_path / "out"
    (tiny,) = read_rows(out)
    run_folders = sorted((out / "runs").iterdir())
    assert [p.name for p in run_folders] == [f"0000-{tiny['key']}"]
    run = run_folders[0]
    # The folder the worker was told to write is absolute (a Dask worker's working directory need not be ours).
    assert Path(tiny["folder"]).is_absolute() and Path(tiny["folder"]) == run.resolve()
    assert {"metrics.json", "recording.mcap", "recording.rrd", "scenario.resolved.yaml", "plan.csv",
            "closed_loop.csv"} <= {p.name for p in run.iterdir()}

    metrics = json.loads((run / "metrics.json").read_text(encoding="utf-8"))
    (record,) = [json.loads(line) for line in (out / "results.jsonl").read_text(encoding="utf-8").splitlines()]
    assert metrics == record["metrics"]
    # The same run as run 0 of the metrics-only small sweep (start x 5, seed 0): same key, same results.
    pool0 = read_rows(pool_sweep[0])[0]
    assert pool0["key"] == tiny["key"]
    assert comparable([row({**record, "metrics": metrics})]) == comparable([pool0])

    with open(run / "recording.mcap", "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert sum(1 for _ in reader.iter_messages()) > 0
    assert summary is not None and any(c.topic == "/closed_loop/state" for c in summary.channels.values())
    verify = subprocess.run([RERUN_CLI, "rrd", "verify", str(run / "recording.rrd")], capture_output=True, text=True,
                            timeout=120)
    assert verify.returncode == 0, verify.stderr


def test_a_run_the_safety_layer_stopped_is_its_own_outcome_never_a_success_or_a_collision():
    from stack.sweep.report import outcome, summarise

    stopped = {"status": "ok", "plan.found": True, "closed_loop.success": False, "closed_loop.collision": False,
               "closed_loop.jackknife": False, "closed_loop.outcome": "stopped_safe", "open_loop.success": True}
    assert outcome(stopped, "closed_loop") == "stopped safe"
    s = summarise([stopped], 1)
    assert s.outcomes["closed_loop"] == {"stopped safe": 1} and s.success["closed_loop"].k == 0


def test_the_report_spreads_the_observers_final_geometry_error_over_the_runs():
    from stack.sweep.report import markdown, summarise
    from stack.sweep.table import row

    def record(i, estimated):
        geometry = {"believed": {"axle_distance_m": 3.85}, "sigma": {"axle_distance_m": 0.03},
                    "estimated": {"hitch_offset_m": 1.2, "trailer_wheelbase_m": 2.7, "axle_distance_m": estimated,
                                  "hitch_bias_deg": 0.25},
                    "simulated": {"hitch_offset_m": 1.209, "trailer_wheelbase_m": 2.723, "axle_distance_m": 3.932,
                                  "hitch_bias_deg": 0.3}}
        return {"index": i, "key": str(i), "status": "ok", "seed": i, "start": {"x": 0, "y": 0, "yaw_deg": 0, "hitch_deg": 0},
                "params": {}, "metrics": {"plan": {"found": True}, "runs": {}, "geometry": geometry}}

    rows = [row(record(i, 3.932 + d)) for i, d in enumerate((0.01, -0.02, 0.0))]
    s = summarise(rows, 3)
    assert s.geometry["axle_distance_m"].n == 3 and s.geometry["axle_distance_m"].max == pytest.approx(0.02)
    assert s.geometry["hitch_bias_deg"].p50 == pytest.approx(0.05)
    text = markdown(s, {"name": "g"}, {})
    assert "## Estimated geometry" in text and "| axle distance L_H + L_T [m] | 3 |" in text
    assert summarise([row(dict(record(0, 1.0), metrics={"plan": {"found": True}, "runs": {}}))], 1).geometry is None


def test_a_sweep_over_rig_presets_reports_each_rig_apart():
    from stack.sweep.report import markdown, summarise

    def run(preset, success, final, clearance, found=True):
        return {"status": "ok", "vehicle.preset": preset, "plan.found": found, "plan.refined": found,
                "closed_loop.success": success, "closed_loop.collision": False, "closed_loop.jackknife": False,
                "closed_loop.outcome": "goal" if success else "stopped_safe",
                "closed_loop.final_position_error_m": final, "closed_loop.min_clearance_m": clearance}

    rows = [run("tractor_semitrailer_eu", True, 0.05, 0.2), run("tractor_semitrailer_eu", False, 1.0, 0.04),
            run("daycab_53ft", True, 0.08, 0.3)]
    s = summarise(rows, 3)
    eu, us = s.rigs["tractor_semitrailer_eu"], s.rigs["daycab_53ft"]
    assert (eu.success.k, eu.success.n, us.success.k, us.success.n) == (1, 2, 1, 1)
    assert eu.outcomes == {"success": 1, "stopped safe": 1} and eu.least_clearance == 0.04
    text = markdown(s, {"name": "rigs"}, {})
    assert "## By rig" in text and "| `daycab_53ft` | 1/1" in text
    assert summarise([{k: v for k, v in rows[0].items() if k != "vehicle.preset"}], 1).rigs is None


def test_every_outcome_has_its_colour_in_the_plots():
    from stack.sweep.plots import COLOURS
    from stack.sweep.report import outcome

    ran = {"status": "ok", "plan.found": True}
    rows = [{"status": "error"}, {"status": "ok", "plan.found": False}, {**ran, "closed_loop.success": True},
            {**ran, "closed_loop.collision": True}, {**ran, "closed_loop.jackknife": True},
            {**ran, "closed_loop.outcome": "controller_failure"}, {**ran, "closed_loop.outcome": "stopped_safe"},
            {**ran, "closed_loop.outcome": "time_limit"}]
    outcomes = {outcome(r, "closed_loop") for r in rows}
    assert len(outcomes) == 8 and outcomes <= set(COLOURS)
