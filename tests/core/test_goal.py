"""Distance of the trailer to its goal pose."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.core.angles import wrap_angle
from stack.core.config import Goal, GoalTolerance
from stack.core.goal import goal_errors, in_goal
from stack.core.kinematics import state_from_trailer
from stack.core.vehicle import VehicleParams

P = VehicleParams()


def test_wrap_angle_range():
    a = wrap_angle(np.array([0.0, math.pi, -math.pi, 3 * math.pi + 0.1, -0.1]))
    np.testing.assert_allclose(a, [0.0, -math.pi, -math.pi, -math.pi + 0.1, -0.1], atol=1e-12)


def test_goal_errors_measure_the_trailer_axle_and_wrap_the_yaw():
    goal = Goal(x=1.0, y=2.0, yaw=math.radians(179.0), tolerance=GoalTolerance(0.3, math.radians(5.0)))
    x = state_from_trailer(1.3, 2.4, math.radians(-178.0), 0.2, P)  # 0.5 m away, 3 deg across the +-180 seam
    pos, yaw = goal_errors(x, goal, P)
    assert float(pos) == pytest.approx(0.5)
    assert math.degrees(float(yaw)) == pytest.approx(3.0)
    assert not in_goal(x, goal, P)  # too far
    near = state_from_trailer(1.1, 2.1, math.radians(-178.0), 0.2, P)
    assert in_goal(near, goal, P)
    turned = state_from_trailer(1.1, 2.1, math.radians(170.0), 0.2, P)
    assert not in_goal(turned, goal, P)  # 9 deg off
