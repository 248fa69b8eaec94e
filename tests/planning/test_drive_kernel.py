"""The compiled drive kernel is the numpy rollout, number for number: primitives and goal-connection schedules."""

from __future__ import annotations

import numpy as np
import pytest

from stack.core.vehicle import VehicleParams
from stack.planning.drive_kernel import DriveKernel, ForwardKernel
from stack.planning.primitives import (drive, forward_rollout, holds_virtual_steer, reverse_rollout, virtual_command,
                                      virtual_steer_set)

P = VehicleParams()
TRUCK = VehicleParams(wheelbase=3.9, hitch_offset=0.9, trailer_wheelbase=7.6, width=2.5, trailer_width=2.55,
                      trailer_front=6.0, trailer_rear=1.8, max_steer=np.radians(35.0))
"""A rig of another size and the other reverse law (it steers the hitch): the kernels take the rig as an input."""


def _random_state(rng) -> np.ndarray:
    psi1 = rng.uniform(-3.0, 3.0)
    return np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), psi1, psi1 + rng.uniform(-0.9, 0.9)])


@pytest.mark.parametrize("rig", [P, TRUCK], ids=["car", "truck"])
def test_the_kernel_reproduces_the_numpy_primitives_and_their_feasibility_over_random_states(rig):
    kernel = DriveKernel.build(rig, 0.1, 10, 7)
    rng = np.random.default_rng(7)
    infeasible = 0
    for _ in range(200):
        x0 = _random_state(rng)
        # Beyond the admissible set too, so that some primitives leave the steering limit.
        delta_t = virtual_steer_set(x0[2] - x0[3], 7, rig) * rng.uniform(1.0, 1.6)
        if len(delta_t) == 0:
            continue
        a, b = reverse_rollout(x0, delta_t, 1.0, 0.1, 10, rig), kernel.primitives(x0, delta_t, 1.0)
        np.testing.assert_allclose(b.x, a.x, atol=1e-12)
        np.testing.assert_allclose(b.u, a.u, atol=1e-12)
        np.testing.assert_array_equal(b.feasible, a.feasible)
        np.testing.assert_array_equal(b.gear, a.gear)
        infeasible += int((~a.feasible).sum())
    # The feasibility flag was exercised both ways (steering the hitch clips its steer: always feasible).
    assert infeasible > 0 if holds_virtual_steer(rig) else infeasible == 0


def test_the_kernel_reproduces_a_schedule_of_unequal_lengths_over_several_chunks():
    kernel = DriveKernel.build(P, 0.1, 10, 4)
    rng = np.random.default_rng(3)
    for _ in range(30):
        x0 = _random_state(rng)
        lengths = rng.integers(1, 38, size=3)  # three branches, chunks padded, one branch slot empty
        steps = int(lengths.max())
        delta_t = rng.uniform(-0.6, 0.6, size=(3, steps))
        v_t = rng.uniform(0.5, 1.2, size=3) * -1.0
        moving = np.arange(steps)[None, :] < lengths[:, None]
        xs, us, ok = drive(x0, 3, steps, 0.1, lambda k, x: virtual_command(x, v_t, delta_t[:, k], moving[:, k], P), P)
        kx, ku, kok = kernel.schedule(x0, delta_t, v_t, moving)
        np.testing.assert_allclose(kx, xs, atol=1e-11)
        np.testing.assert_allclose(ku, us, atol=1e-11)
        np.testing.assert_array_equal(kok, ok)


def test_a_kernel_refuses_more_branches_than_it_is_wide():
    kernel = DriveKernel.build(P, 0.1, 5, 3)
    with pytest.raises(ValueError, match="3 primitives"):
        kernel.primitives(np.zeros(4), np.zeros(5), 1.0)
    with pytest.raises(ValueError, match="at most 3"):
        kernel.schedule(np.zeros(4), np.zeros((4, 6)), np.ones(4), np.ones((4, 6), dtype=bool))


@pytest.mark.parametrize("rig", [P, TRUCK], ids=["car", "truck"])
def test_the_forward_kernel_reproduces_the_numpy_forward_primitives_over_random_states(rig):
    kernel = ForwardKernel.build(rig, 0.1, 10, 7)
    rng = np.random.default_rng(5)
    for _ in range(50):
        x0, speed = _random_state(rng), rng.uniform(0.3, 1.5)
        a, b = forward_rollout(x0, 7, speed, 0.1, 10, rig), kernel.primitives(x0, speed)
        np.testing.assert_allclose(b.x, a.x, atol=1e-12)
        np.testing.assert_allclose(b.u, a.u, atol=1e-15)
        np.testing.assert_array_equal(b.steer, a.steer)
        np.testing.assert_array_equal(b.gear, a.gear)
        np.testing.assert_array_equal(b.feasible, a.feasible)


def test_kernels_on_generated_code_give_the_interpreted_numbers(tmp_path):
    from stack.optim.compiled import CodeCache
    from stack.planning.drive_kernel import SearchKernels

    notices: list[str] = []
    compiled = SearchKernels(CodeCache(tmp_path, notices.append))
    reverse, forward = compiled.get(P, 0.1, 10, 3), compiled.forward(P, 0.1, 10, 3)
    assert list(tmp_path.glob("search_drive-*.so")) and list(tmp_path.glob("search_forward-*.so"))
    assert not any("interpreted" in n for n in notices)
    plain_reverse, plain_forward = DriveKernel.build(P, 0.1, 10, 3), ForwardKernel.build(P, 0.1, 10, 3)
    rng = np.random.default_rng(3)
    for _ in range(20):
        x0 = _random_state(rng)
        delta_t = np.array([0.3, 0.0, -0.3])
        np.testing.assert_allclose(reverse.primitives(x0, delta_t, 1.0).x, plain_reverse.primitives(x0, delta_t, 1.0).x,
                                   rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(forward.primitives(x0, 1.0).x, plain_forward.primitives(x0, 1.0).x,
                                   rtol=0.0, atol=1e-12)


def test_a_nodes_own_steer_set_found_in_the_kernel_is_virtual_steer_set_number_for_number():
    kernel = DriveKernel.build(P, 0.1, 10, 7)
    rng = np.random.default_rng(9)
    empty = 0
    for _ in range(300):
        x0 = _random_state(rng) if rng.random() < 0.8 else np.array([0.0, 0.0, rng.uniform(0.8, 1.0), 0.0])
        delta_t = virtual_steer_set(x0[2] - x0[3], 7, P)
        own = kernel.node_primitives(x0, 1.0)
        if len(delta_t) == 0:
            assert own is None
            empty += 1
            continue
        np.testing.assert_array_equal(own.steer, delta_t)
        ref = kernel.primitives(x0, delta_t, 1.0)
        np.testing.assert_allclose(own.x, ref.x, rtol=0.0, atol=1e-12)
        np.testing.assert_array_equal(own.feasible, ref.feasible)
    assert 0 < empty < 300
