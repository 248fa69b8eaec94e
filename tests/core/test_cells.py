"""The world-to-cell lookup (stack.core.cells): the array form and the compiled one of a point agree."""

from __future__ import annotations

import numpy as np

from stack.core.cells import cell_lookup, cell_value


def test_cell_value_is_cell_lookup_of_one_point_edges_and_outside_included():
    rng = np.random.default_rng(2)
    values = rng.normal(size=(7, 11))
    origin, res = (-1.5, 2.0), 0.25
    points = np.concatenate((rng.uniform([-2.0, 1.5], [1.5, 4.2], (2000, 2)),
                             origin + res * np.array([[0, 0], [11, 0], [0, 7], [10.999, 6.999], [-1e-9, 0]])))
    expected = cell_lookup(values, origin, res, points, np.inf)
    got = np.array([cell_value(values, origin[0], origin[1], res, px, py, np.inf) for px, py in points])
    np.testing.assert_array_equal(got, expected)
    assert np.isinf(got).any() and np.isfinite(got).any()
