"""The compiled moving-obstacle bookkeeping (stack.control.moving_kernel) against its array forms."""

from __future__ import annotations

import numpy as np
import pytest

from stack.control.moving_kernel import nearest_joined_into
from stack.control.prediction import FAR, nearest_discs
from stack.optim.blocks import soft_min_np


@pytest.mark.parametrize("n_discs", [0, 2, 3, 7])
def test_the_loop_keeps_the_nearest_discs_and_joins_the_rows_as_the_array_forms_do(n_discs):
    rng = np.random.default_rng(n_discs)
    gaps, discs = rng.uniform(-0.5, 6.0, (5, 2, n_discs)), rng.uniform(-9.0, 9.0, (5, n_discs, 3))
    static = rng.uniform(-0.2, 3.0, (5, 2))
    kept, rows = np.empty((5, 2, 3, 3)), np.empty((5, 2))
    nearest_joined_into(gaps, discs, static, 40.0, FAR, kept, rows)
    want, want_gaps = nearest_discs(gaps, discs, 3)
    for t in range(5):
        for body in range(2):
            order = np.argsort(want_gaps[t, body], kind="stable")
            np.testing.assert_array_equal(kept[t, body], want[t, body, order])
    joined = soft_min_np(np.stack((static, soft_min_np(want_gaps, 40.0)), axis=-1), 40.0)
    np.testing.assert_allclose(rows, joined, rtol=0, atol=1e-12)
    if n_discs == 0:  # nothing moving: the rows are the static terms
        np.testing.assert_array_equal(rows, static)
