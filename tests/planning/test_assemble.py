"""Pieces both searches share (stack.planning.assemble): joining branches, the read-only Plan, the outcome."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from stack.core.plan import PlanningFailed
from stack.core.vehicle import VehicleParams
from stack.planning.assemble import ExploredLog, assemble_plan, conclude, join_branches, with_stops
from stack.planning.search import SearchEnd


@dataclass(frozen=True)
class Entry:
    state: np.ndarray
    parent: int
    branch: np.ndarray
    inputs: np.ndarray


def _branch(start: float, n: int) -> np.ndarray:
    """``n`` samples moving x from ``start`` in steps of -1, row 0 the start."""
    return np.array([[start - k, 0.0, 0.0, 0.0] for k in range(n + 1)])


ROOT = Entry(np.zeros(4), -1, np.zeros((1, 4)), np.zeros(2))
A = Entry(_branch(0.0, 2)[-1], 0, _branch(0.0, 2), np.array([-1.0, 0.1]))  # one input held over the branch
ENTRIES = [ROOT, A]


def test_join_walks_the_parents_and_the_tip_need_not_be_stored():
    tip = Entry(_branch(-2.0, 3)[-1], 1, _branch(-2.0, 3), np.array([[-1.0, 0.2], [-1.0, 0.3], [-1.0, 0.4]]))
    x, u = join_branches(ENTRIES, tip)
    np.testing.assert_array_equal(x[:, 0], [0.0, -1.0, -2.0, -3.0, -4.0, -5.0])
    np.testing.assert_array_equal(u, [[-1.0, 0.1], [-1.0, 0.1], [-1.0, 0.2], [-1.0, 0.3], [-1.0, 0.4], [0.0, 0.4]])


def test_join_of_the_root_alone_is_one_sample_at_rest():
    x, u = join_branches(ENTRIES, ROOT)
    assert x.shape == (1, 4) and u.tolist() == [[0.0, 0.0]]


def test_assemble_plan_is_read_only_with_gears_and_times():
    plan = assemble_plan(join_branches(ENTRIES, A), 0.1, ExploredLog(VehicleParams()).tree(), None)
    np.testing.assert_allclose(plan.t, [0.0, 0.1, 0.2])
    assert plan.gear.tolist() == [-1, -1, 0]
    for a in (plan.t, plan.x, plan.u, plan.gear):
        assert not a.flags.writeable


def test_conclude_raises_with_the_reason_and_what_was_explored():
    log = ExploredLog(VehicleParams())
    log.add(np.zeros((2, 3, 4)), np.array([True, False]))
    with pytest.raises(PlanningFailed) as e:
        conclude("hybrid_astar", SearchEnd(None, "budget", 7), 0.1, log, 1.5)
    assert (e.value.reason, e.value.stats.expansions, e.value.stats.generated) == ("budget", 7, 2)
    assert e.value.stats.planning_time_s == 1.5 and e.value.explored.collided.tolist() == [True, False]
    plan = conclude("paper", SearchEnd(join_branches(ENTRIES, A), "found", 3), 0.1, log, 0.5)
    assert (plan.stats.algorithm, plan.stats.reason, plan.stats.expansions, len(plan.t)) == ("paper", "found", 3, 3)


def test_a_gear_change_gets_a_stop_long_enough_to_turn_the_wheels():
    x = np.arange(7.0)[:, None] * np.ones((1, 4))
    u = np.array([[1.0, 0.2], [1.0, 0.2], [1.0, 0.2], [-1.0, -0.3], [-1.0, -0.3], [-1.0, -0.3], [0.0, -0.3]])
    xs, us = with_stops((x, u), 0.1, 0.6)  # 0.5 rad to turn at 0.6 rad/s: 0.83 s, 9 samples
    assert len(xs) == len(us) == 7 + 9
    np.testing.assert_array_equal(xs[:4], x[:4])
    np.testing.assert_array_equal(xs[3:13], np.repeat(x[3:4], 10, axis=0))  # the cusp sample, held
    np.testing.assert_array_equal(us[3:12], np.tile([0.0, -0.3], (9, 1)))  # at rest, the wheels at the next angle
    np.testing.assert_array_equal(us[12:], u[3:])
    np.testing.assert_array_equal(xs[12:], x[3:])


def test_a_path_in_one_gear_and_its_final_rest_get_no_stop():
    x = np.zeros((4, 4))
    u = np.array([[-1.0, 0.1], [-1.0, 0.2], [-1.0, 0.2], [0.0, 0.2]])
    xs, us = with_stops((x, u), 0.1, 0.6)
    assert xs is x and us is u
