"""``stack-run --strict`` gives a run the safety layer stopped for good an exit code of its own."""

from __future__ import annotations

import argparse
from pathlib import Path

from stack import cli


class _Never:
    requested = False


def _out(closed: dict):
    metrics = {"plan": {"found": True, "algorithm": "hybrid_astar", "planning_time_s": 0.1, "expansions": 1,
                        "length_m": 1.0, "goal_position_error_m": 0.0, "goal_yaw_error_deg": 0.0,
                        "min_clearance_m": 0.5, "max_abs_hitch_deg": 0.0, "refine_reason": "not asked for"},
               "runs": {"closed_loop": closed}}
    return type("Out", (), {"interrupted": False, "metrics": metrics})()


def test_stopped_safe_exits_6_with_strict_and_0_without(capsys):
    closed = {"outcome": "stopped_safe", "collision": False, "jackknife": False, "safety_stops": 1,
              "stops": [{"t_s": 3.2, "reason": "the trailer would come 0.01 m from map.obstacles[0]"}],
              "stopped_reason": "stopped at 3.2 s: ...; no plan from where it stands (no_path)"}
    strict = argparse.Namespace(strict=True)
    assert cli._report(_out(closed), strict, _Never(), Path("."), 0.0) == cli.EXIT_STOPPED_SAFE == 6
    printed = capsys.readouterr().out
    assert "safety stop at 3.2 s: the trailer would come 0.01 m" in printed and "stopped safe: stopped at" in printed
    assert cli._report(_out(closed), argparse.Namespace(strict=False), _Never(), Path("."), 0.0) == 0
    collided = dict(closed, outcome="collision", collision=True)
    assert cli._report(_out(collided), strict, _Never(), Path("."), 0.0) == cli.EXIT_UNSAFE
