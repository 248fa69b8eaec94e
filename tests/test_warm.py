"""stack-warm: the scenarios run once with nothing written, then the wait for the compiles; bad input exits 2."""

from __future__ import annotations

from pathlib import Path

from stack import warm

PARALLEL = Path(__file__).resolve().parents[1] / "scenarios" / "parallel.yaml"


def test_warming_runs_each_scenario_and_reports_the_compiles_done(monkeypatch, capsys):
    monkeypatch.setenv("STACK_NO_COMPILE", "1")  # nothing to wait for: the run alone
    assert warm.main([str(PARALLEL)]) == 0
    err = capsys.readouterr().err
    assert f"warming {PARALLEL}" in err and "closed_loop run" in err and "compiled code ready in" in err


def test_a_bad_scenario_exits_2_and_names_the_file(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nstart: {x: 0}\n")
    assert warm.main([str(bad)]) == 2
    assert "bad.yaml" in capsys.readouterr().err
