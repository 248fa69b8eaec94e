"""A CasADi function called through its buffer (stack.optim.buffered) gives the numbers of a plain call."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from stack.optim.buffered import BufferedFunction


def test_a_buffered_call_equals_a_plain_call_with_column_major_arguments_and_fresh_outputs():
    a, b = ca.SX.sym("a", 3, 2), ca.SX.sym("b")
    f = ca.Function("f", [a, b], [ca.sin(a) * b, ca.sum1(a)])
    buffered = BufferedFunction(f)
    rng = np.random.default_rng(1)
    for _ in range(5):
        a_val, b_val = rng.normal(size=(3, 2)), rng.normal()
        # A [3, 2] argument is a C-ordered [2, 3] array: its transpose.
        got = buffered(a_val.T.copy(), b_val)
        want = [np.asarray(v) for v in f(a_val, b_val)]
        np.testing.assert_allclose(got[0], want[0].ravel(order="F"), rtol=1e-15)
        np.testing.assert_allclose(got[1], want[1].ravel(order="F"), rtol=1e-15)
    first = buffered(np.ones(6), 1.0)[0]
    buffered(np.zeros(6), 1.0)
    assert np.all(first == np.sin(1.0))  # outputs are copies, not views of the buffer


def test_a_buffered_call_refuses_a_wrong_number_of_inputs_and_sparse_inputs():
    a = ca.SX.sym("a", 2)
    with pytest.raises(TypeError, match="takes 1 inputs"):
        BufferedFunction(ca.Function("g", [a], [2 * a]))(np.ones(2), np.ones(2))
    s = ca.SX.sym("s", ca.Sparsity.diag(3))
    with pytest.raises(ValueError, match="sparse"):
        BufferedFunction(ca.Function("h", [s], [s * 2]))


def test_with_nonzeros_a_sparse_input_takes_its_nonzeros_and_the_stats_are_the_last_evaluations():
    s, x = ca.SX.sym("s", ca.Sparsity.diag(3)), ca.SX.sym("x", 3)
    f = ca.Function("h", [s, x], [ca.mtimes(s, x), s * 2])
    buffered = BufferedFunction(f, nonzeros=True)
    got = buffered(np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0]))
    want = f(ca.DM(ca.Sparsity.diag(3), [1.0, 2.0, 3.0]), [4.0, 5.0, 6.0])
    np.testing.assert_array_equal(got[0], np.asarray(want[0]).ravel())
    np.testing.assert_array_equal(got[1], np.asarray(want[1].nonzeros()))  # a sparse output comes as nonzeros
    # A solver's statistics come from the buffer's own evaluation.
    h = ca.DM.eye(2)
    qp = ca.conic("qp", "qrqp", {"h": h.sparsity(), "a": ca.Sparsity.dense(1, 2)},
                  {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False})
    solver = BufferedFunction(qp, nonzeros=True)
    args = {"h": [1.0, 1.0], "g": [1.0, -1.0], "a": [1.0, 1.0], "lba": [1.0], "uba": [1.0], "lbx": [-9.0, -9.0],
            "ubx": [9.0, 9.0]}
    x_opt = solver(*(args.get(n, np.zeros(qp.nnz_in(i))) for i, n in enumerate(qp.name_in())))[0]
    np.testing.assert_allclose(x_opt, [-0.5, 1.5], atol=1e-12)
    assert solver.stats()["success"]
    args["lba"] = [2.0]  # lba > uba: CasADi's argument check raises, as on a plain call
    with pytest.raises(RuntimeError, match="Ill-posed"):
        solver(*(args.get(n, np.zeros(qp.nnz_in(i))) for i, n in enumerate(qp.name_in())))


def test_a_fresh_buffer_call_gives_a_plain_calls_numbers_call_after_call_and_its_last_stats():
    from stack.optim.buffered import FreshBufferCall

    s, x = ca.SX.sym("s", ca.Sparsity.diag(3)), ca.SX.sym("x", 3)
    f = ca.Function("h", [s, x], [ca.mtimes(s, x)])
    call = FreshBufferCall(f)
    assert call.stats() == {}
    rng = np.random.default_rng(4)
    for _ in range(3):
        d, v = rng.normal(size=3), rng.normal(size=3)
        got = call(d, v)[0]
        np.testing.assert_allclose(got, np.asarray(f(ca.DM(ca.Sparsity.diag(3), d.tolist()), v)).ravel(), rtol=1e-15)


def test_bound_inputs_are_filled_once_and_a_call_passes_only_the_ones_before_them():
    x, rig, dt = ca.SX.sym("x", 2), ca.SX.sym("rig", 3), ca.SX.sym("dt")
    f = ca.Function("f", [x, rig, dt], [x * rig[0] + rig[1:] * dt])
    buffered = BufferedFunction(f, bound=(np.array([2.0, 3.0, 4.0]), 0.5))
    np.testing.assert_allclose(buffered(np.array([1.0, -1.0]))[0], [3.5, 0.0], rtol=1e-15)
    np.testing.assert_allclose(buffered(np.array([0.0, 1.0]))[0], [1.5, 4.0], rtol=1e-15)
    with pytest.raises(TypeError, match="takes 1 inputs"):
        buffered(np.ones(2), np.ones(3))
    with pytest.raises(ValueError, match="fewer than the 4 bound"):
        BufferedFunction(f, bound=(1.0, 2.0, 3.0, 4.0))
