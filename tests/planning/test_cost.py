"""Hybrid A*'s cost-to-come increments and queue priority (stack.planning.cost)."""

from __future__ import annotations

import numpy as np
import pytest

from stack.core.config import PlannerConfig
from stack.planning.cost import cost_to_come, priority

CFG = PlannerConfig(step_length=1.5, forward_penalty=2.0, steer_penalty=0.2, steer_change_penalty=0.5,
                    gear_change_penalty=5.0, heuristic_weight=3.0)
STEER = np.array([0.3, 0.0, -0.3, 0.3])
GEAR = np.array([-1, -1, -1, 1], dtype=np.int8)


def test_from_the_start_only_travel_and_steering_count():
    g = cost_to_come(2.0, 0, 0.0, STEER, GEAR, CFG)
    travel = np.array([1.5, 1.5, 1.5, 3.0])  # forward travel at twice the price
    np.testing.assert_allclose(g, 2.0 + travel + 0.2 * np.abs(STEER) * 1.5, rtol=0, atol=1e-15)


def test_within_a_gear_a_change_of_steer_costs_and_a_change_of_gear_costs_its_penalty():
    g = cost_to_come(0.0, -1, 0.1, STEER, GEAR, CFG)
    base = cost_to_come(0.0, 0, 0.0, STEER, GEAR, CFG)
    np.testing.assert_allclose(g - base, [0.5 * 0.2, 0.5 * 0.1, 0.5 * 0.4, 5.0], atol=1e-12)
    # The same from a forward parent: the reverse branches change gear, the forward one changes steer.
    g = cost_to_come(0.0, 1, 0.1, STEER, GEAR, CFG)
    np.testing.assert_allclose(g - base, [5.0, 5.0, 5.0, 0.5 * 0.2], atol=1e-12)


def test_the_cost_always_grows():
    rng = np.random.default_rng(0)
    steer = rng.uniform(-0.5, 0.5, 50)
    gear = rng.choice(np.array([-1, 1], dtype=np.int8), 50)
    for parent_gear in (-1, 0, 1):
        assert np.all(cost_to_come(4.0, parent_gear, 0.2, steer, gear, CFG) >= 4.0 + CFG.step_length)


def test_priority_inflates_the_cost_to_go():
    assert priority(2.0, 1.5, CFG) == pytest.approx(2.0 + 3.0 * 1.5)
