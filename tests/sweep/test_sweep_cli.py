"""stack-sweep's command line: bad invocations exit 2 with one line on stderr and create nothing."""

from __future__ import annotations

import pytest


@pytest.mark.parametrize("args, fragment", [
    (["--workers", "0"], "error: --workers must be >= 1, got 0"),
    (["--workers", "-3"], "error: --workers must be >= 1, got -3"),
    (["--workers", "two"], "error: stack-sweep: argument --workers: invalid int value: 'two' (see --help)"),
    (["--no-such-option"], "error: stack-sweep: unrecognized arguments: --no-such-option (see --help)"),
], ids=["workers-0", "workers-negative", "workers-not-a-number", "unknown-option"])
def test_bad_command_line_exits_2_with_one_line(args, fragment, small_sweep, tmp_path, run_cli):
    res = run_cli([small_sweep, *args, "--out", tmp_path / "out"])
    assert res.rc == 2
    assert res.err == fragment + "\n"
    assert res.out == ""
    assert not (tmp_path / "out").exists()


def test_missing_sweep_file_exits_2_naming_it(tmp_path, run_cli):
    missing = tmp_path / "nowhere.yaml"
    res = run_cli([missing, "--out", tmp_path / "out"])
    assert res.rc == 2
    assert res.err == f"error: {missing}: no such file\n"
    assert not (tmp_path / "out").exists()


def test_no_arguments_exits_2(run_cli):
    res = run_cli([])
    assert res.rc == 2
    assert res.err.count("\n") == 1 and "the following arguments are required: sweep" in res.err

