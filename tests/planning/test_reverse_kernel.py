"""The compiled reverse-primitive kernel is the numpy rollout, number for number."""

from __future__ import annotations

import numpy as np
import pytest

from stack.core.vehicle import VehicleParams
from stack.planning.primitives import reverse_rollout, virtual_steer_set
from stack.planning.reverse_kernel import ReverseKernel

P = VehicleParams()


def test_the_kernel_reproduces_the_numpy_rollout_and_its_feasibility_over_random_states():
    kernel = ReverseKernel.build(P, 1.0, 0.1, 10, 7)
    rng = np.random.default_rng(7)
    infeasible = 0
    for _ in range(200):
        psi1 = rng.uniform(-3.0, 3.0)
        x0 = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), psi1, psi1 + rng.uniform(-0.9, 0.9)])
        # Beyond the admissible set too, so that some primitives leave the steering limit.
        delta_t = virtual_steer_set(x0[2] - x0[3], 7, P) * rng.uniform(1.0, 1.6)
        if len(delta_t) == 0:
            continue
        a, b = reverse_rollout(x0, delta_t, 1.0, 0.1, 10, P), kernel(x0, delta_t)
        np.testing.assert_allclose(b.x, a.x, atol=1e-12)
        np.testing.assert_allclose(b.u, a.u, atol=1e-12)
        np.testing.assert_array_equal(b.feasible, a.feasible)
        np.testing.assert_array_equal(b.gear, a.gear)
        infeasible += int((~a.feasible).sum())
    assert infeasible > 0  # the feasibility flag was exercised both ways


def test_a_kernel_refuses_another_number_of_primitives():
    kernel = ReverseKernel.build(P, 1.0, 0.1, 5, 3)
    with pytest.raises(ValueError, match="3 primitives"):
        kernel(np.zeros(4), np.zeros(5))
