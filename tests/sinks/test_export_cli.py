"""stack-metrics: metrics recomputed from the MCAP log alone agree with the in-memory runs and with metrics.json.

The synthetic sessions of conftest get a resolved scenario that reads back (their map, rig and goal, and a model
error), and their per-tick errors are redone as the live loop computes them: against the reference of the
believed rig (the initial plan's, then from a replan on the adopted plan's), with the true rig's geometry.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from stack.core.config import ControllerConfig, DisturbanceConfig, ModelError, PlannerConfig, SensorsConfig, SimConfig, StartPose
from stack.core.goal import goal_errors
from stack.core.kinematics import trailer_axle
from stack.core.reference import Reference, tracking_errors
from stack.core.rig import actual_vehicle
from stack.core.world import FootprintChecker
from stack.export_cli import main
from stack.metrics import PlanSegment, result_metrics, tick_errors
from stack.scenario import MapSpec, Obstacle, Scenario, dump
from stack.sinks.files import write_json
from stack.sinks.mcap_read import read_session
from stack.sinks.mcap_sink import McapSink

NO_MODEL_ERROR = ModelError(wheelbase=0.0, hitch_offset=0.0, trailer_wheelbase=0.0, steer_lag=0.0)
BIG_MODEL_ERROR = ModelError(wheelbase=0.1, hitch_offset=0.2, trailer_wheelbase=0.3, steer_lag=0.0)
"""Large enough that errors computed with the believed rig's geometry differ visibly from the true rig's."""


def scenario_of(context, model_error: ModelError) -> Scenario:
    """A scenario with the synthetic session's map, rig, start and goal."""
    world, p, x0 = context.world, context.vehicle, context.plan.x[0]
    tx, ty = trailer_axle(x0, p)
    obstacles = tuple(Obstacle("polygon", tuple(map(tuple, o.tolist()))) for o in world.obstacles)
    return Scenario(name=context.scenario_name, vehicle=p, map=MapSpec(world.bounds, world.resolution, obstacles),
                    start=StartPose(float(tx), float(ty), float(x0[3]), float(x0[2] - x0[3])), goal=context.goal,
                    planner=PlannerConfig(), controller=ControllerConfig(),
                    disturbances=DisturbanceConfig(model_error=model_error), sim=SimConfig())


def live(session, model_error: ModelError):
    """The session with a readable resolved scenario, its errors redone tick by tick as stack.loop does: against
    the initial plan's reference, from a replan's tick on against ``Reference.of_plan(replan, believed, t0=t)``."""
    ctx = session.context
    sc = scenario_of(ctx, model_error)
    actual = actual_vehicle(ctx.vehicle, model_error)
    checker = FootprintChecker.build(sc.world, actual)
    records, results, runs = {}, {}, {}
    for label, recs in session.records.items():
        redone = []
        ref = Reference.of_plan(ctx.plan, ctx.vehicle)
        for r in recs:
            if r.replan is not None:
                ref = Reference.of_plan(r.replan, ctx.vehicle, t0=r.t)
            e_ct, e_yaw = tracking_errors(ref, r.x, actual)
            redone.append(dataclasses.replace(r, e_ct=float(e_ct[0]), e_yaw=float(e_yaw[0]),
                                              clearance=float(checker.clearance(r.x))))
        records[label] = redone
        results[label] = dataclasses.replace(session.results[label], **{
            k: np.array([getattr(r, k) for r in redone]) for k in ("e_ct", "e_yaw", "clearance")})
        # As the pipeline: the simulated rig, and the number of replans.
        runs[label] = {**result_metrics(results[label], ctx.goal, actual),
                       "replans": int(len(results[label].replan_times))}
    return dataclasses.replace(session, context=dataclasses.replace(ctx, resolved_yaml=dump(sc)), records=records,
                               results=results, metrics={**session.metrics, "runs": runs})


def metrics_json(session) -> dict:
    """metrics.json as the pipeline writes it: result_metrics of the in-memory RunResults (see :func:`live`)."""
    return {"scenario": session.context.scenario_name, "runs": session.metrics["runs"]}


def write_run(folder, session, drive) -> None:
    folder.mkdir(parents=True)
    drive([McapSink(folder / "recording.mcap")], session)
    write_json(folder / "metrics.json", metrics_json(session))


@pytest.fixture(scope="module")
def logs(tmp_path_factory, make_session, drive):
    base = tmp_path_factory.mktemp("logs")
    sessions = {"a": live(make_session(seed=3), BIG_MODEL_ERROR),
                "b": live(make_session(seed=4, ticks={"open_loop": 25, "closed_loop": 30}), NO_MODEL_ERROR)}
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
    rig = actual_vehicle(s.context.vehicle, BIG_MODEL_ERROR)
    for label, res in s.results.items():
        row = rows[label]
        assert (row["ticks"], row["outcome"], row["seed"]) == (len(res.t), res.outcome, 3)
        assert math.isclose(row["rms_cross_track_m"], float(np.sqrt(np.mean(res.e_ct**2))), rel_tol=1e-12)
        assert math.isclose(row["max_yaw_error_deg"], float(np.degrees(np.abs(res.e_yaw).max())), rel_tol=1e-12)
        pos, _ = goal_errors(res.x[-1], s.context.goal, rig)
        assert math.isclose(row["final_position_error_m"], float(pos), rel_tol=1e-12)
        travel = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(trailer_axle(res.x, rig), axis=0), axis=1))))
        settled = res.e_ct[travel >= 3.0]
        assert 0 < len(settled) < len(res.e_ct)
        assert math.isclose(row["rms_cross_track_settled_m"], float(np.sqrt(np.mean(settled**2))), rel_tol=1e-12)
        assert math.isclose(row["max_cross_track_settled_m"], float(np.abs(settled).max()), rel_tol=1e-12)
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


def rewrite_errors(src, dst, change, suffix: str = "/errors") -> None:
    """Copy an MCAP record by record with the mcap writer, passing every message of the topics ending in ``suffix``
    (the per-tick Errors ones by default) through ``change``; a ``change`` that returns None drops the message."""
    with open(src, "rb") as f, open(dst, "wb") as out:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        w = Writer(out, compression=CompressionType.ZSTD)
        w.start(profile="", library="test rewrite")
        schemas = {sid: w.register_schema(s.name, s.encoding, s.data) for sid, s in summary.schemas.items()}
        channels = {cid: w.register_channel(c.topic, c.message_encoding, schemas[c.schema_id], dict(c.metadata))
                    for cid, c in summary.channels.items()}
        for m in reader.iter_metadata():
            w.add_metadata(m.name, dict(m.metadata))
        for _, channel, msg in reader.iter_messages(log_time_order=False):
            data = msg.data
            if channel.topic.endswith(suffix):
                changed = change(json.loads(data))
                if changed is None:
                    continue
                data = json.dumps(changed).encode()
            w.add_message(channels[channel.id], log_time=msg.log_time, data=data, publish_time=msg.publish_time,
                          sequence=msg.sequence)
        w.finish()


def falsify(m: dict) -> dict:
    """A wrong error computation: offsets that change every error metric."""
    return {**m, "e_ct": m["e_ct"] + 0.3, "e_yaw": -2.0 * m["e_yaw"] + 0.01, "clearance": m["clearance"] - 1.5}


@pytest.fixture(scope="module")
def altered(logs, tmp_path_factory):
    """Run a's log with a falsified error channel, in a folder of its own next to a's metrics.json."""
    base, _ = logs
    folder = tmp_path_factory.mktemp("altered")
    rewrite_errors(base / "synthetic" / "a" / "recording.mcap", folder / "recording.mcap", falsify)
    (folder / "metrics.json").write_bytes((base / "synthetic" / "a" / "metrics.json").read_bytes())
    return folder


def test_an_altered_error_channel_gives_the_same_metrics(logs, altered, capsys):
    base, sessions = logs
    logged = {r.result.run: r.result for r in read_session(altered / "recording.mcap").runs}
    for label, res in sessions["a"].results.items():  # the copy does carry the falsified errors
        np.testing.assert_allclose(logged[label].e_ct, res.e_ct + 0.3, rtol=0, atol=1e-12)
        np.testing.assert_allclose(logged[label].clearance, res.clearance - 1.5, rtol=0, atol=1e-12)
    rows = []
    for path in (base / "synthetic" / "a" / "recording.mcap", altered / "recording.mcap"):
        code, out, err = run_cli(capsys, str(path), "--json")
        assert code == 0, err
        rows.append([{k: v for k, v in r.items() if k != "path"} for r in json.loads(out)])
    assert rows[0] == rows[1]
    assert {"rms_cross_track_settled_m", "max_cross_track_settled_m"} <= set(rows[0][0])


def test_check_passes_on_the_original_and_on_the_altered_copy(logs, altered, capsys):
    base, _ = logs
    for folder in (base / "synthetic" / "a", altered):
        code, _, err = run_cli(capsys, str(folder), "--check")
        assert code == 0, err
        assert "mismatch" not in err


def test_check_catches_a_wrong_error_computation_in_the_live_path(altered, tmp_path, capsys):
    """metrics.json computed from the falsified per-tick errors (as a broken live loop would write it) fails."""
    folder = tmp_path / "run"
    folder.mkdir()
    log = folder / "recording.mcap"
    log.write_bytes((altered / "recording.mcap").read_bytes())
    session = read_session(log)
    rig = actual_vehicle(session.vehicle, BIG_MODEL_ERROR)
    write_json(folder / "metrics.json", {"runs": {r.result.run: result_metrics(r.result, session.goal, rig)
                                                  for r in session.runs}})
    code, _, err = run_cli(capsys, str(log), "--check")
    assert code == 1
    for key in ("rms_cross_track_m", "max_yaw_error_deg", "min_clearance_m", "rms_cross_track_settled_m"):
        assert f"closed_loop vs {folder / 'metrics.json'}: {key}:" in err
        assert f"open_loop vs {folder / 'metrics.json'}: {key}:" in err


def test_errors_take_the_true_rigs_geometry(logs, capsys):
    """Session a has a large model error: with the believed rig's geometry the errors would differ."""
    base, sessions = logs
    code, out, err = run_cli(capsys, str(base / "synthetic" / "a"), "--json")
    assert code == 0, err
    rows = {r["run"]: r for r in json.loads(out)}
    ctx = sessions["a"].context
    for label, res in sessions["a"].results.items():
        e_ct, _, clearance = tick_errors(res.t, res.x, [PlanSegment(0.0, ctx.plan.t, ctx.plan.x, ctx.plan.u)],
                                         ctx.world, ctx.vehicle, ctx.vehicle)
        assert np.abs(res.e_ct - e_ct).max() > 0.01 and np.abs(res.clearance - clearance).max() > 1e-3
        assert not math.isclose(rows[label]["rms_cross_track_m"], float(np.sqrt(np.mean(e_ct**2))), rel_tol=1e-3)
        assert math.isclose(rows[label]["rms_cross_track_m"], float(np.sqrt(np.mean(res.e_ct**2))), rel_tol=1e-12)


def test_a_log_whose_scenario_does_not_read_back_fails_with_exit_2(make_session, drive, tmp_path, capsys):
    path = tmp_path / "recording.mcap"
    drive([McapSink(path)], make_session(seed=5))  # its resolved YAML is a stub without a map
    code, out, err = run_cli(capsys, str(path), "--json")
    assert code == 2
    assert "resolved scenario" in err and "map" in err
    assert json.loads(out) == []


REPLAN_TICK = 12


@pytest.fixture(scope="module")
def replanned(tmp_path_factory, make_session, drive):
    """A run folder whose closed-loop run adopted a new plan at :data:`REPLAN_TICK`, and its live session."""
    folder = tmp_path_factory.mktemp("replanned") / "run"
    session = live(make_session(seed=6, replan_at=REPLAN_TICK), BIG_MODEL_ERROR)
    write_run(folder, session, drive)
    return folder, session


def adopted(session):
    """The closed-loop record that replanned."""
    return next(r for r in session.records["closed_loop"] if r.replan is not None)


def test_replans_read_back_on_the_runs_clock(replanned):
    folder, session = replanned
    logged = read_session(folder / "recording.mcap")
    runs = {r.result.run: r for r in logged.runs}
    rec = adopted(session)
    assert rec.k == REPLAN_TICK and runs["open_loop"].replans == ()
    (got,) = runs["closed_loop"].replans
    np.testing.assert_array_equal(got.t, np.asarray(rec.replan.t) + rec.t)  # as Reference.of_plan(plan, p, t0=t)
    for name in ("x", "u", "gear", "steer"):
        np.testing.assert_array_equal(getattr(got, name), getattr(rec.replan, name))
    np.testing.assert_array_equal(runs["closed_loop"].result.replan_times, [rec.t])
    assert runs["open_loop"].result.replan_times.shape == (0,)
    np.testing.assert_array_equal(logged.plan.steer, session.context.plan.steer)


def test_errors_after_a_replan_are_to_the_adopted_plan(replanned, capsys):
    folder, session = replanned
    code, out, err = run_cli(capsys, str(folder), "--json")
    assert code == 0, err
    rows = {r["run"]: r for r in json.loads(out)}
    assert (rows["closed_loop"]["replans"], rows["open_loop"]["replans"]) == (1, 0)
    res, ctx = session.results["closed_loop"], session.context
    rig = actual_vehicle(ctx.vehicle, BIG_MODEL_ERROR)
    initial = PlanSegment(0.0, ctx.plan.t, ctx.plan.x, ctx.plan.u)
    rec = adopted(session)
    replan = PlanSegment(rec.t, np.asarray(rec.replan.t) + rec.t, rec.replan.x, rec.replan.u)
    world = scenario_of(ctx, BIG_MODEL_ERROR).world
    e_ct, e_yaw, _ = tick_errors(res.t, res.x, [initial, replan], world, ctx.vehicle, rig)
    np.testing.assert_allclose(e_ct, res.e_ct, rtol=0, atol=1e-12)  # the live loop's, tick by tick
    np.testing.assert_allclose(e_yaw, res.e_yaw, rtol=0, atol=1e-12)
    only_initial, _, _ = tick_errors(res.t, res.x, [initial], world, ctx.vehicle, rig)
    before = res.t < rec.t
    np.testing.assert_array_equal(only_initial[before], e_ct[before])
    assert np.abs(only_initial[~before] - e_ct[~before]).max() > 0.05  # the segment matters
    assert math.isclose(rows["closed_loop"]["rms_cross_track_m"], float(np.sqrt(np.mean(res.e_ct**2))),
                        rel_tol=1e-12)
    assert math.isclose(rows["closed_loop"]["max_yaw_error_deg"], float(np.degrees(np.abs(res.e_yaw).max())),
                        rel_tol=1e-12)


def test_check_passes_on_a_run_that_replanned(replanned, capsys):
    folder, _ = replanned
    code, _, err = run_cli(capsys, str(folder), "--check")
    assert code == 0, err
    assert "mismatch" not in err


def shift_plan(m: dict) -> dict:
    """The replanned plan moved 0.5 m sideways (in y)."""
    return {**m, "x": [[r[0], r[1] + 0.5, r[2], r[3]] for r in m["x"]]}


@pytest.mark.parametrize("change, key", [(shift_plan, "rms_cross_track_m"), (lambda m: None, "replans")])
def test_an_altered_replan_fails_the_check(replanned, tmp_path, capsys, change, key):
    """A replan moved by 0.5 m changes the recomputed errors; a dropped one changes the count."""
    folder, _ = replanned
    rewrite_errors(folder / "recording.mcap", tmp_path / "recording.mcap", change, suffix="/replan")
    (tmp_path / "metrics.json").write_bytes((folder / "metrics.json").read_bytes())
    code, _, err = run_cli(capsys, str(tmp_path), "--check")
    assert code == 1
    assert f"closed_loop vs {tmp_path / 'metrics.json'}: {key}:" in err
    assert "open_loop" not in err
    if key == "replans":
        assert "replans: log 0 != recorded 1" in err


def test_a_moving_obstacle_runs_distances_waits_and_what_the_replay_hit_are_recomputed_from_its_log(tmp_path,
                                                                                                   capsys):
    """``aisle_crossing`` without disturbances, run into a folder: the replay hits the pedestrian and the tracker
    waits for them. The log alone gives back both runs' closest approach, the wait and what was hit, and --check
    holds them to metrics.json."""
    from stack.core.config import DisturbanceConfig
    from stack.run_folder import run_into_folder
    from pathlib import Path

    from stack.scenario import load

    sc = load(Path(__file__).resolve().parents[2] / "scenarios" / "aisle_crossing.yaml")
    none = DisturbanceConfig(steer_bias=0.0, steer_noise=0.0, speed_scale_error=0.0, trailer_yaw_rate_noise=0.0,
                             process_noise_position=0.0, process_noise_yaw=0.0, initial_offset=0.0,
                             initial_yaw_offset=0.0, model_error=NO_MODEL_ERROR)
    folder = tmp_path / "run"
    folder.mkdir()
    run_into_folder(folder, dataclasses.replace(sc, disturbances=none, sensors=SensorsConfig.exact()), 0)
    recorded = json.loads((folder / "metrics.json").read_text())["runs"]
    assert main(["--json", str(folder)]) == 0
    rows = {r["run"]: r for r in json.loads(capsys.readouterr().out)}
    assert rows["open_loop"]["hit"] == recorded["open_loop"]["hit"] == sc.map.moving[0].name
    for run in ("open_loop", "closed_loop"):
        assert rows[run]["min_moving_distance_m"] == pytest.approx(recorded[run]["min_moving_distance_m"], abs=1e-12)
        assert rows[run]["moving_wait_s"] == pytest.approx(recorded[run]["moving_wait_s"], abs=1e-12)
    assert rows["closed_loop"]["moving_wait_s"] > 1.0 and rows["open_loop"]["min_moving_distance_m"] < 0.0
    assert main(["--check", str(folder)]) == 0
