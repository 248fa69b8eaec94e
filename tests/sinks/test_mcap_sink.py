"""McapSink: drive it with a synthetic session, read the .mcap back with CRC validation and compare with the records."""

from __future__ import annotations

import base64
import dataclasses
import io
import json
import subprocess
import sys
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, DataEnd
from mcap.stream_reader import CRCValidationError, StreamReader

from stack.core.kinematics import trailer_axle
from stack.sinks.mcap_read import read_session
from stack.sinks.mcap_sink import McapSink, foxglove_schema

RERUN_CLI = str(Path(sys.executable).with_name("rerun"))
PER_TICK_TOPICS = ("state", "input", "reference", "errors", "solver", "scene", "tf/car", "tf/trailer")
STATIC_TOPICS = {"/map/occupancy": "foxglove.Grid", "/map/inflated": "foxglove.Grid",
                 "/map/scene": "foxglove.SceneUpdate", "/plan/scene": "foxglove.SceneUpdate",
                 "/plan/explored": "foxglove.SceneUpdate", "/plan/states": "trailer_stack.Plan"}


@pytest.fixture(scope="module")
def mcap_path(tmp_path_factory, session, drive) -> Path:
    path = tmp_path_factory.mktemp("mcap") / "recording.mcap"
    drive([McapSink(path)], session)
    return path


def messages(path: Path, topic: str) -> list[dict]:
    with open(path, "rb") as f:
        return [json.loads(m.data) for _, _, m in make_reader(f, validate_crcs=True).iter_messages(topics=[topic])]


def test_summary_counts_one_message_per_tick(mcap_path, session):
    with open(mcap_path, "rb") as f:
        summary = make_reader(f, validate_crcs=True).get_summary()
    topics = {c.topic: c for c in summary.channels.values()}
    counts = {c.topic: summary.statistics.channel_message_counts[cid] for cid, c in summary.channels.items()}
    want = dict.fromkeys(STATIC_TOPICS, 1)
    for run, res in session.results.items():
        want.update({f"/{run}/{name}": len(res.t) for name in PER_TICK_TOPICS})
    assert counts == want
    assert all(c.message_encoding == "json" for c in topics.values())
    schemas = {c.topic: summary.schemas[c.schema_id] for c in topics.values()}
    assert {t: schemas[t].name for t in STATIC_TOPICS} == STATIC_TOPICS
    assert schemas["/closed_loop/tf/car"].name == "foxglove.FrameTransform"
    assert schemas["/closed_loop/errors"].name == "trailer_stack.Errors"
    assert all(s.encoding == "jsonschema" for s in schemas.values())
    assert schemas["/closed_loop/scene"].data == foxglove_schema("SceneUpdate")
    assert summary.chunk_indexes and all(ci.compression == "zstd" for ci in summary.chunk_indexes)


def test_every_message_satisfies_its_embedded_schema(mcap_path):
    validators, n = {}, 0
    with open(mcap_path, "rb") as f:
        for schema, _, message in make_reader(f, validate_crcs=True).iter_messages():
            if schema.id not in validators:
                doc = json.loads(schema.data)
                validators[schema.id] = jsonschema.validators.validator_for(doc)(doc)
            validators[schema.id].validate(json.loads(message.data))
            n += 1
    assert n > 500 and len(validators) == 9


@pytest.mark.parametrize("run", ["open_loop", "closed_loop"])
def test_decoded_runs_equal_the_in_memory_records(mcap_path, session, run):
    logged = {r.result.run: r for r in read_session(mcap_path).runs}[run]
    want, got = session.results[run], logged.result
    for field in ("t", "x", "x_measured", "u_command", "u_applied", "e_ct", "e_yaw", "clearance", "solve_ms",
                  "iterations", "failed"):
        np.testing.assert_array_equal(getattr(got, field), getattr(want, field), err_msg=field)
    assert got.outcome == want.outcome and logged.finished
    np.testing.assert_array_equal(logged.x_reference, np.array([r.x_reference for r in session.records[run]]))
    assert logged.recorded_metrics == session.metrics["runs"][run]


def test_solver_channel_carries_the_horizon(mcap_path, session):
    msgs = messages(mcap_path, "/closed_loop/solver")
    for m, rec in zip(msgs, session.records["closed_loop"]):
        np.testing.assert_array_equal(np.array(m["predicted"]), rec.diagnostics.predicted)
        np.testing.assert_array_equal(np.array(m["reference"]), rec.diagnostics.reference)
        assert (m["status"], m["failed"], m["iterations"]) == (rec.diagnostics.status, rec.diagnostics.failed,
                                                               rec.diagnostics.iterations)
    assert all(m["predicted"] == [] for m in messages(mcap_path, "/open_loop/solver"))


def test_frame_transforms_place_the_bodies(mcap_path, session):
    p = session.context.vehicle
    for body in ("car", "trailer"):
        msgs = messages(mcap_path, f"/closed_loop/tf/{body}")
        for m, rec in zip(msgs, session.records["closed_loop"]):
            origin, yaw = (rec.x[:2], rec.x[2]) if body == "car" else (trailer_axle(rec.x, p), rec.x[3])
            assert (m["parent_frame_id"], m["child_frame_id"]) == ("map", f"closed_loop/{body}")
            np.testing.assert_allclose([m["translation"]["x"], m["translation"]["y"]], origin, atol=1e-12)
            q = m["rotation"]
            np.testing.assert_allclose(2 * np.arctan2(q["z"], q["w"]), np.angle(np.exp(1j * yaw)), atol=1e-12)
            assert m["timestamp"]["sec"] * 10**9 + m["timestamp"]["nsec"] == round(rec.t * 1e9)


def test_grid_holds_the_occupancy_map(mcap_path, session):
    grid = session.context.grid
    for topic, occupied in (("/map/occupancy", grid.occupied), ("/map/inflated", session.context.inflated.occupied)):
        (m,) = messages(mcap_path, topic)
        ny, nx = occupied.shape
        cells = np.frombuffer(base64.b64decode(m["data"]), dtype=np.uint8).reshape(ny, m["column_count"])
        np.testing.assert_array_equal(cells == 100, occupied)
        assert (m["pose"]["position"]["x"], m["pose"]["position"]["y"]) == grid.origin
        assert m["cell_size"] == {"x": grid.resolution, "y": grid.resolution} and m["row_stride"] == nx


def test_scene_trace_segments_accumulate(mcap_path, session):
    msgs = messages(mcap_path, "/open_loop/scene")
    ids = [{e["id"] for e in m["entities"]} for m in msgs]
    assert all({"open_loop/car", "open_loop/trailer", "open_loop/hitch", f"open_loop/trace/{k}"} <= s
               for k, s in enumerate(ids))
    assert not any("open_loop/horizon" in s for s in ids)
    (explored,) = messages(mcap_path, "/plan/explored")
    kinds = [len(line["indices"]) // 2 for line in explored["entities"][0]["lines"]]
    n_prim, n_samples = session.context.explored.trailer_xy.shape[:2]
    assert sum(kinds) == n_prim * (min(n_samples, 4) - 1)


def test_metadata_holds_scenario_goal_vehicle_and_metrics(mcap_path, session):
    logged = read_session(mcap_path)
    ctx = session.context
    assert (logged.scenario_name, logged.seed, logged.resolved_yaml) == (ctx.scenario_name, ctx.seed,
                                                                         ctx.resolved_yaml)
    assert logged.goal == ctx.goal and logged.vehicle == ctx.vehicle
    assert logged.metrics == session.metrics


def test_the_plan_reads_back_exactly(mcap_path, session):
    plan, want = read_session(mcap_path).plan, session.context.plan
    for name in ("t", "x", "u", "gear"):
        np.testing.assert_array_equal(getattr(plan, name), getattr(want, name))
    assert want.steer is None and plan.steer is None  # a search path has no actuator angle
    assert messages(mcap_path, "/plan/states")[0]["steer"] == []


REPLAN_TICK = 9


@pytest.fixture(scope="module")
def replanned(tmp_path_factory, make_session, drive):
    """A session whose closed-loop run replans at :data:`REPLAN_TICK` (its plans carry an actuator angle), logged."""
    session = make_session(seed=6, replan_at=REPLAN_TICK)
    path = tmp_path_factory.mktemp("replan") / "recording.mcap"
    drive([McapSink(path)], session)
    return path, session, session.records["closed_loop"][REPLAN_TICK]


def test_a_replan_is_one_plan_message_at_its_tick_on_the_runs_clock(replanned):
    path, session, rec = replanned
    assert rec.replan is not None
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        logged = [(schema, m) for schema, _, m in reader.iter_messages(topics=["/closed_loop/replan"])]
    topics = {c.topic: c for c in summary.channels.values()}
    assert "/open_loop/replan" not in topics and topics["/closed_loop/replan"].metadata == {"run": "closed_loop"}
    ((schema, m),) = logged
    assert schema.name == "trailer_stack.Plan" and m.log_time == m.publish_time == round(rec.t * 1e9)
    doc = json.loads(m.data)
    jsonschema.validate(doc, json.loads(schema.data))
    np.testing.assert_array_equal(doc["t"], np.asarray(rec.replan.t) + rec.t)
    np.testing.assert_array_equal(doc["x"], rec.replan.x)
    np.testing.assert_array_equal(doc["u"], rec.replan.u)
    np.testing.assert_array_equal(doc["gear"], rec.replan.gear)
    np.testing.assert_array_equal(doc["steer"], rec.replan.steer)
    (initial,) = messages(path, "/plan/states")
    np.testing.assert_array_equal(initial["steer"], session.context.plan.steer)
    np.testing.assert_array_equal(read_session(path).plan.steer, session.context.plan.steer)


def test_a_replan_is_drawn_in_the_runs_scene_from_its_tick(replanned):
    path, session, rec = replanned
    scenes = messages(path, "/closed_loop/scene")
    assert len(scenes) == len(session.records["closed_loop"])  # still one scene update per tick
    drawn = [[e for e in m["entities"] if e["id"] == "closed_loop/replan"] for m in scenes]
    assert [k for k, d in enumerate(drawn) if d] == [REPLAN_TICK]
    (entity,) = drawn[REPLAN_TICK]
    assert entity["lifetime"] == {"sec": 0, "nsec": 0}  # stays until the next replan replaces it
    (line,) = entity["lines"]
    xy = np.array([[q["x"], q["y"]] for q in line["points"]])
    np.testing.assert_allclose(xy, trailer_axle(rec.replan.x, session.context.vehicle), atol=1e-12)
    assert not any(e["id"].endswith("/replan") for m in messages(path, "/open_loop/scene") for e in m["entities"])


def test_rerun_mcap_check_passes_and_catches_truncation(mcap_path, tmp_path):
    ok = subprocess.run([RERUN_CLI, "mcap", "check", str(mcap_path)], capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stdout + ok.stderr
    cut = tmp_path / "cut.mcap"
    data = mcap_path.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    bad = subprocess.run([RERUN_CLI, "mcap", "check", str(cut)], capture_output=True, text=True, timeout=120)
    assert bad.returncode != 0


def test_crcs_are_written_and_catch_a_flipped_byte(mcap_path):
    data = mcap_path.read_bytes()
    records = list(StreamReader(io.BytesIO(data), emit_chunks=True, validate_crcs=True).records)
    assert all(r.uncompressed_crc != 0 for r in records if isinstance(r, Chunk))
    assert next(r for r in records if isinstance(r, DataEnd)).data_section_crc != 0
    # Metadata sits outside the (zstd-checked) chunks: only the data-section CRC guards it.
    flipped = bytearray(data)
    flipped[data.index(b"name: synthetic")] ^= 0x01
    with pytest.raises(CRCValidationError):
        list(StreamReader(io.BytesIO(bytes(flipped)), validate_crcs=True).records)


def test_close_twice_is_harmless(tmp_path, session, drive):
    path = tmp_path / "r.mcap"
    sink = McapSink(path)
    drive([sink], session)
    sink.close({})
    assert len(read_session(path).runs) == 2


def test_same_run_gives_the_same_bytes(tmp_path, session, drive):
    # Simulation time stamps everything, so a regression diff of two logs shows only real differences.
    paths = [tmp_path / "a.mcap", tmp_path / "b.mcap"]
    for path in paths:
        drive([McapSink(path)], session)
    assert paths[0].read_bytes() == paths[1].read_bytes()


def test_non_finite_values_come_back_as_nan(tmp_path, session, drive, make_session):
    s = make_session(ticks={"closed_loop": 6})
    recs = s.records["closed_loop"]
    recs[2] = dataclasses.replace(recs[2], e_ct=float("nan"), clearance=float("inf"))
    path = tmp_path / "nan.mcap"
    drive([McapSink(path)], s)
    got = read_session(path).runs[0].result
    assert np.isnan(got.e_ct[2]) and np.isnan(got.clearance[2])
    np.testing.assert_array_equal(np.delete(got.e_ct, 2), np.delete(s.results["closed_loop"].e_ct, 2))
    assert messages(path, "/closed_loop/errors")[2]["clearance"] is None


def test_moving_obstacles_are_drawn_in_every_tick_of_each_runs_scene(tmp_path, make_session, drive):
    from stack.core.geometry import box_polygon
    from stack.core.moving import MovingObstacle

    walker = MovingObstacle.build("walker", box_polygon(0.0, 0.0, 0.5, 0.5, 0.0),
                                  [(0.0, -8.0, 5.0, 0.0), (3.0, 4.0, 5.0, 0.0)])
    session = make_session(moving=(walker,))
    path = tmp_path / "recording.mcap"
    drive([McapSink(path)], session)
    for run, records in session.records.items():
        scenes = messages(path, f"/{run}/scene")
        assert len(scenes) == len(records)
        for msg, rec in zip(scenes, records):
            (entity,) = [e for e in msg["entities"] if e["id"] == f"{run}/moving/walker"]
            (line,) = entity["lines"]
            xy = np.array([[q["x"], q["y"]] for q in line["points"]])
            np.testing.assert_allclose(xy, walker.polygon_at(rec.t), atol=1e-12)
    errors = messages(path, "/closed_loop/errors")
    assert all("moving_clearance" in m for m in errors)


def test_the_plan_says_whether_it_was_refined(mcap_path, session):
    (plan,) = messages(mcap_path, "/plan/states")
    assert plan["status"] == session.context.plan.refinement_status
    assert plan["status"].startswith("search path")


def test_a_safety_stop_is_one_message_at_its_tick_and_the_run_reads_back_with_it(tmp_path, session, drive):
    from stack.core.records import Stop

    k, records = 7, session.records["closed_loop"]
    stop = Stop(float(records[k].t), 0.012, 0.4, "the trailer would come 0.012 m from map.obstacles[0] within 0.40 m")
    swept = [dataclasses.replace(r, safety_clearance=(0.5 - 0.01 * i) if i < k + 3 else float("inf"),
                                 stop=stop if i == k else None, stopping=i >= k) for i, r in enumerate(records)]
    result = dataclasses.replace(session.results["closed_loop"], outcome="stopped_safe", stops=(stop,),
                                 stopped_reason="stopped at 0.7 s: ...; no plan from where it stands (no_path)",
                                 safety_clearance=np.array([r.safety_clearance for r in swept]),
                                 stopping=np.array([r.stopping for r in swept]))
    stopped = dataclasses.replace(session, records={**session.records, "closed_loop": swept},
                                  results={**session.results, "closed_loop": result})
    path = tmp_path / "recording.mcap"
    drive([McapSink(path)], stopped)
    (doc,) = messages(path, "/closed_loop/safety")
    assert doc["k"] == k and doc["t"] == stop.t and doc["reason"] == stop.reason and doc["clearance"] == 0.012
    assert not messages(path, "/open_loop/safety")
    logged = {r.result.run: r.result for r in read_session(path).runs}
    assert logged["closed_loop"].stops == (stop,) and logged["closed_loop"].stopped_reason == result.stopped_reason
    np.testing.assert_array_equal(np.nan_to_num(logged["closed_loop"].safety_clearance, nan=np.inf),
                                  result.safety_clearance)
    assert logged["open_loop"].stops == ()


def test_the_geometry_estimate_is_one_message_per_tick_that_has_one(tmp_path, session, drive):
    from stack.core.records import GEOMETRY_COLUMNS, GeometryEstimate

    records = session.records["closed_loop"]
    estimates = [GeometryEstimate(1.159 + 0.001 * i, 2.693, 0.002, 0.05, 0.05, 0.008, 0.07 - 0.001 * i)
                 for i in range(len(records))]
    estimated = [dataclasses.replace(r, diagnostics=dataclasses.replace(r.diagnostics, geometry=g))
                 for r, g in zip(records, estimates)]
    path = tmp_path / "recording.mcap"
    drive([McapSink(path)], dataclasses.replace(session, records={**session.records, "closed_loop": estimated}))
    docs = messages(path, "/closed_loop/geometry")
    assert [d["k"] for d in docs] == [r.k for r in records]
    for doc, g in zip(docs, estimates):
        assert [doc[c] for c in GEOMETRY_COLUMNS] == list(g.row())
    assert not messages(path, "/open_loop/geometry")  # the replay has no observer
    logged = {r.result.run: r.result for r in read_session(path).runs}
    np.testing.assert_array_equal(logged["closed_loop"].geometry, np.array([g.row() for g in estimates]))
    assert np.isnan(logged["open_loop"].geometry).all()
