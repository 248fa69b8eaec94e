"""The tracker's reference clock (stack.control.cusp_gate): it waits at a cusp for the rig, then runs late."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.control.cusp_gate import CuspGate
from stack.core.config import CuspConfig

CFG = CuspConfig(tolerance=0.15, stop_speed=0.1, max_wait=2.0)


def test_the_window_ends_at_the_next_cusp_and_runs_on_time_while_the_rig_keeps_up(out_and_back):
    gate = CuspGate(out_and_back(), CFG)
    assert gate.advance(1.0, np.array([1.0, 0.0]), 1.0) == (1.0, 3.0)
    assert gate.advance(2.9, np.array([2.9, 0.0]), 1.0) == (2.9, 3.0)
    # At the cusp, stopped within the tolerance: released at once, no lag, nothing left to hold for.
    tau, until = gate.advance(3.0, np.array([2.95, 0.0]), 0.05)
    assert tau == pytest.approx(3.0) and until == math.inf and gate.lag == 0.0
    assert gate.advance(3.4, np.array([3.0, 0.0]), 0.0) == (pytest.approx(3.4), math.inf)


def test_a_lagging_rig_holds_the_reference_at_the_cusp_until_it_arrives_and_stops(out_and_back):
    gate = CuspGate(out_and_back(), CFG)
    assert gate.advance(3.0, np.array([2.5, 0.0]), 1.0) == (3.0, 3.0)  # 0.5 m short: held
    assert gate.advance(3.4, np.array([2.9, 0.0]), 0.5) == (3.0, 3.0)  # close, but still moving
    assert gate.lag == pytest.approx(0.4)
    tau, until = gate.advance(3.6, np.array([3.0, 0.0]), 0.02)  # there and stopped: released
    assert tau == pytest.approx(3.0) and until == math.inf
    # From then on the reference runs late by the wait.
    assert gate.advance(4.0, np.array([3.0, 0.0]), 0.0)[0] == pytest.approx(3.4)


def test_a_rig_that_never_reaches_the_cusp_is_released_after_the_longest_wait(out_and_back):
    gate = CuspGate(out_and_back(), CFG)
    for t in np.arange(3.0, 4.95, 0.1):
        assert gate.advance(float(t), np.array([2.0, 0.0]), 0.0) == (3.0, 3.0)
    tau, until = gate.advance(5.0, np.array([2.0, 0.0]), 0.0)
    assert until == math.inf and tau == pytest.approx(3.0)
