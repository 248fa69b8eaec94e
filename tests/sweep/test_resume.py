"""--resume: after a crash (torn results.jsonl), after a real Ctrl-C, with nothing left to do, with stale records."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from stack.sweep.store import read_records

ROOT = Path(__file__).resolve().parents[2]


def test_resume_after_a_crash_runs_only_the_missing_runs(copy_pool_sweep, pool_sweep, small_sweep, tmp_path,
                                                         run_cli, read_rows, comparable):
    folder = copy_pool_sweep(tmp_path / "crashed")
    lines = (folder / "results.jsonl").read_text(encoding="utf-8").splitlines(keepends=True)
    assert len(lines) == 4
    # Two whole records, a third run that raised, and half of the fourth line (the crash hit mid-write).
    errored = json.loads(lines[2])
    errored.update(status="error", error="RuntimeError: simulated", metrics=None)
    torn = lines[3][: len(lines[3]) // 2]
    (folder / "results.jsonl").write_text("".join(lines[:2]) + json.dumps(errored) + "\n" + torn, encoding="utf-8")
    for f in ("results.parquet", "results.csv", "report.md"):
        (folder / f).unlink()
    before = read_records(folder / "results.jsonl")
    assert (len(before.done()), before.bad_lines) == (2, 1)

    res = run_cli([small_sweep, "--resume", "--out", folder, "--workers", "2"])
    assert res.rc == 0, res.err
    assert "small: 4 runs of straight (`start.x` (2) product `seed` (2)); 2 already recorded, 2 to run" in res.out
    assert "for 2 runs this session" in (folder / "report.md").read_text(encoding="utf-8")

    after = read_records(folder / "results.jsonl")
    # The torn line was sealed off: the two new records follow it intact, the old ones are kept as they were.
    assert (after.lines, after.bad_lines) == (5, 1)
    assert after.done() == {json.loads(line)["key"] for line in lines}
    new_keys = {json.loads(line)["key"] for line in
                (folder / "results.jsonl").read_text(encoding="utf-8").splitlines()[4:]}
    assert new_keys == {errored["key"], json.loads(lines[3])["key"]}
    # And the table is the one the uninterrupted sweep made.
    resumed, whole = read_rows(folder), read_rows(pool_sweep[0])
    assert len(resumed) == 4
    assert comparable(resumed) == comparable(whole)


def _wait_for_first_record(proc: subprocess.Popen, results: Path, timeout: float = 180.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if proc.poll() is not None:
            pytest.fail(f"stack-sweep ended before it could be interrupted: {proc.communicate()}")
        if results.exists() and results.read_bytes().endswith(b"\n"):
            return
        time.sleep(0.05)
    proc.kill()
    proc.communicate()
    pytest.fail("stack-sweep recorded no run in time")


def test_ctrl_c_exits_130_keeping_what_finished_and_resume_completes_it(small_sweep, pool_sweep, tmp_path, run_cli,
                                                                       read_rows, comparable):
    # One worker: when the first run is recorded the next ones are still queued or running. The runs take
    # about a second each, so on a loaded machine the test's own process can be descheduled for as long as
    # the sweep needs to finish before the signal lands; such an attempt tests nothing, and is made again.
    for attempt in range(3):
        folder = tmp_path / f"interrupted{attempt}"
        proc = subprocess.Popen([sys.executable, "-m", "stack.sweep.cli", str(small_sweep), "--workers", "1",
                                 "--out", str(folder)], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
        _wait_for_first_record(proc, folder / "results.jsonl")
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=180)
        outran = proc.returncode == 0 and len(read_records(folder / "results.jsonl").done()) == 4
        if not outran:
            break
    assert proc.returncode == 130, (out, err)
    assert "interrupted: waiting for the" in out
    assert "interrupted; rerun with --resume to run the rest" in err and "Traceback" not in err

    recorded = read_records(folder / "results.jsonl")
    n = len(recorded.done())
    assert 1 <= n < 4 and recorded.bad_lines == 0
    # What finished is in the table and the report, which says the sweep is incomplete.
    assert len(read_rows(folder)) == n
    assert f"runs recorded: {n} of 4 (**incomplete**: {4 - n} not recorded yet; --resume)" in \
        (folder / "report.md").read_text(encoding="utf-8")

    res = run_cli([small_sweep, "--resume", "--out", folder, "--workers", "2"])
    assert res.rc == 0, res.err
    assert f"{n} already recorded, {4 - n} to run" in res.out
    assert read_records(folder / "results.jsonl").lines == 4  # each run recorded once
    assert comparable(read_rows(folder)) == comparable(read_rows(pool_sweep[0]))
    assert "runs recorded: 4 of 4\n" in (folder / "report.md").read_text(encoding="utf-8")


def test_resume_without_out_takes_the_newest_folder_runs_nothing_when_complete_and_skips_stale_records(
        copy_pool_sweep, pool_sweep, small_sweep, tmp_path, monkeypatch, run_cli, read_rows):
    older = copy_pool_sweep(tmp_path / "logs" / "sweeps" / "small" / "20260101-000000")
    newer = copy_pool_sweep(tmp_path / "logs" / "sweeps" / "small" / "20260102-000000")
    (older / "results.jsonl").write_text("", encoding="utf-8")  # resuming this one would run everything
    os.utime(older, (1e9, 1e9))
    older_report = (older / "report.md").read_text(encoding="utf-8")
    # A record of a run the sweep no longer has (its file or scenario changed since).
    first = json.loads((newer / "results.jsonl").read_text(encoding="utf-8").splitlines()[0])
    with open(newer / "results.jsonl", "a", encoding="utf-8") as f:
        f.write(json.dumps({**first, "key": "0123456789abcdef", "index": 7}) + "\n")
    (newer / "results.parquet").unlink()  # and the newer folder is now the most recently changed one
    monkeypatch.chdir(tmp_path)

    res = run_cli([small_sweep, "--resume"])
    assert res.rc == 0, res.err
    assert f"sweep folder: {Path('logs/sweeps/small/20260102-000000')}" in res.out
    assert "4 already recorded, 0 to run" in res.out and "running on" not in res.out
    assert "1 recorded runs are not part of this sweep any more" in res.out
    assert " s for 0 runs this session" in (newer / "report.md").read_text(encoding="utf-8")
    # The table is rebuilt from the records: the same table, without the stale run, which stays in the file.
    assert read_rows(newer) == read_rows(pool_sweep[0])
    assert read_records(newer / "results.jsonl").lines == 5
    # The older folder is left alone.
    assert (older / "report.md").read_text(encoding="utf-8") == older_report
    assert (older / "results.jsonl").read_text(encoding="utf-8") == ""
