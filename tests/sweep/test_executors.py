"""The small sweep for real on the local process pool and on a Dask LocalCluster: the same table either way."""

from __future__ import annotations

import json
import os
import socket

import pyarrow.csv as pacsv

from stack.scenario import load
from stack.sweep.expand import expand
from stack.sweep.spec import load_sweep


def test_process_pool_writes_one_row_per_run_in_run_order(pool_sweep, small_sweep, read_rows):
    folder, res = pool_sweep
    assert "running on a process pool, 2 workers" in res.out
    spec = load_sweep(small_sweep)
    runs = expand(spec, load(spec.scenario))
    rows = read_rows(folder)
    assert len(rows) == len(runs) == 4
    assert [(r["run"], r["key"], r["seed"], r["start.x"]) for r in rows] == \
        [(r.index, r.key, r.seed, dict(r.params)["start.x"]) for r in runs]
    assert all(r["status"] == "ok" and r["error"] is None and r["plan.found"] for r in rows)
    # The runs ran in the pool's worker processes, not in the driver.
    assert all(r["worker"] and r["worker"] != f"{socket.gethostname()}:{os.getpid()}" for r in rows)
    # The manifest lists the same runs; the CSV holds the same table.
    manifest = json.loads((folder / "runs.json").read_text())["runs"]
    assert [m["key"] for m in manifest] == [r["key"] for r in rows]
    csv = pacsv.read_csv(folder / "results.csv")
    assert csv.num_rows == len(rows) and csv.column_names == list(rows[0])
    assert csv.column("key").to_pylist() == [r["key"] for r in rows]


def test_seeds_and_starts_change_the_results(pool_sweep, read_rows):
    # Otherwise comparing tables between executors would prove nothing.
    rows = read_rows(pool_sweep[0])
    assert len({r["closed_loop.rms_cross_track_m"] for r in rows}) == len(rows)
    assert len({r["open_loop.final_position_error_m"] for r in rows}) == len(rows)


def test_dask_local_cluster_gives_the_same_table_as_the_process_pool(pool_sweep, small_sweep, tmp_path, run_cli,
                                                                     read_rows, comparable):
    res = run_cli([small_sweep, "--dask-local", "--workers", "2", "--out", tmp_path / "dask"])
    assert res.rc == 0, res.err
    assert "running on a Dask LocalCluster (127.0.0.1), 2 workers" in res.out
    pool, dask = read_rows(pool_sweep[0]), read_rows(tmp_path / "dask")
    assert len(dask) == len(pool) == 4
    assert all(r["worker"] != f"{socket.gethostname()}:{os.getpid()}" for r in dask)
    assert list(comparable(dask)[0]) == list(comparable(pool)[0])  # same columns, same order
    assert comparable(dask) == comparable(pool)
    # The timing columns are there too, only not compared.
    assert all(r["wall_s"] > 0 and r["closed_loop.solve_time_ms.median"] > 0 for r in dask)
