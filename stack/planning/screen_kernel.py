"""The search's screening of simulated branches in one compiled (numba) loop: hitch limit, disc pre-check and
clearance estimate together.

For every sample of every branch, the discs covering both bodies are looked up in the map's exact clearance
grid: a sample whose discs all clear the margin is safe, the others are left for the exact polygon test, and
the smallest disc gap moved out to the body's side estimates the branch's clearance (the proximity cost). In
numpy these were two passes of a dozen array operations on a few branches of ten samples, thousands of times
a plan (0.2 ms an expansion, measured on the bench grids); one compiled pass does it in microseconds.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from stack.core.cells import cell_value
from stack.core.footprint_kernels import disc_centres_into


@njit(cache=True)
def screen_branches(x, hitch_limit, hitch_offset, trailer_wheelbase, on_trailer, offsets, need, side, grid,
                    origin_x, origin_y, resolution, slack):  # pragma: no cover - compiled
    """Screen branches ``x[B, S, 4]``: ``(hitch_ok[B], doubtful[B, S], estimate[B], exact)``.

    - ``hitch_ok``: every sample keeps ``|psi1 - psi2| <= hitch_limit``;
    - ``doubtful``: on a branch that keeps the hitch, some disc's guaranteed clearance (its cell's exact value
      less ``slack``; -inf off the grid) is below ``need[D]`` (its radius plus the margin), so the discs cannot
      vouch for the sample and the exact test must (``exact``: there is such a sample);
    - ``estimate``: the smallest guaranteed clearance plus ``side[D]`` (how far the disc's rim stands out beyond
      its body's side, less its radius) over the branch [m].

    The discs are those of :class:`~stack.core.footprint.DiscCover` (``on_trailer``, ``offsets``); the grid is
    :class:`~stack.core.world.ExactClearanceGrid`'s ``[ny, nx]`` values with its lower-left ``origin``.
    """
    branches, samples, discs = x.shape[0], x.shape[1], offsets.shape[0]
    hitch_ok = np.ones(branches, dtype=np.bool_)
    doubtful = np.zeros((branches, samples), dtype=np.bool_)
    estimate = np.full(branches, np.inf)
    centres = np.empty((samples, discs, 2))
    for b in range(branches):
        disc_centres_into(x[b], hitch_offset, trailer_wheelbase, on_trailer, offsets, centres)
        for s in range(samples):
            if not abs(x[b, s, 2] - x[b, s, 3]) <= hitch_limit:
                hitch_ok[b] = False
            for d in range(discs):
                bound = cell_value(grid, origin_x, origin_y, resolution, centres[s, d, 0], centres[s, d, 1],
                                   -np.inf) - slack
                if not bound >= need[d]:
                    doubtful[b, s] = True
                estimate[b] = min(estimate[b], bound + side[d])
    exact = False
    for b in range(branches):
        if hitch_ok[b]:
            for s in range(samples):
                exact = exact or doubtful[b, s]
        else:
            doubtful[b, :] = False
    return hitch_ok, doubtful, estimate, exact
