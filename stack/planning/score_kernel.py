"""The scoring of a node's admissible children in one compiled (numba) loop: cost to come, trailer axle,
closed-set cell, goal test and 2-D cost-to-go of each.

Each is a number-sized function written once (:func:`~stack.planning.cost.branch_cost`,
:func:`~stack.planning.node.cell_of`, :func:`~stack.planning.goal_test.in_goal_of`,
:func:`~stack.core.footprint_kernels.trailer_axle_of`); as numpy on a few children at a time they took a
quarter of the search (measured on the bench grids), one loop over the children takes microseconds.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from stack.core.cells import cell_value
from stack.core.footprint_kernels import trailer_axle_of
from stack.planning.cost import branch_cost
from stack.planning.goal_test import in_goal_of
from stack.planning.node import cell_of


@njit(cache=True)
def score_children(ends, steer, gear, clearance, parent_g, parent_gear, parent_steer, weights, hitch_offset,
                   trailer_wheelbase, resolutions, region, cost2d, origin_x, origin_y,
                   resolution):  # pragma: no cover - compiled
    """For children ending at ``ends[K, 4]`` after branches ``(steer[K], gear[K])`` with side ``clearance[K]``:
    ``(g[K], axle[K, 2], cells[K, 4], in_goal[K], h2d[K])``, the last the 2-D cost-to-go grid ``cost2d`` at the
    trailer axle (inf off the grid)."""
    count = ends.shape[0]
    g, axle, h2d = np.empty(count), np.empty((count, 2)), np.empty(count)
    cells, in_goal = np.empty((count, 4), dtype=np.int64), np.empty(count, dtype=np.bool_)
    for k in range(count):
        x_r, y_r, psi1, psi2 = ends[k, 0], ends[k, 1], ends[k, 2], ends[k, 3]
        g[k] = branch_cost(parent_g, parent_gear, parent_steer, steer[k], gear[k], clearance[k], weights)
        axle[k, 0], axle[k, 1] = trailer_axle_of(x_r, y_r, psi1, psi2, hitch_offset, trailer_wheelbase)
        cell = cell_of(x_r, y_r, psi1, psi2, hitch_offset, trailer_wheelbase, resolutions)
        cells[k, 0], cells[k, 1], cells[k, 2], cells[k, 3] = cell
        in_goal[k] = in_goal_of(axle[k, 0], axle[k, 1], psi2, region)
        h2d[k] = cell_value(cost2d, origin_x, origin_y, resolution, axle[k, 0], axle[k, 1], np.inf)
    return g, axle, cells, in_goal, h2d
