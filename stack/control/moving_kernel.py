"""The tracker's per-step moving-obstacle bookkeeping in one compiled (numba) loop: each body's nearest predicted
discs, and its clearance row at the guess with them joined in.

As numpy on these small arrays (a partition, fancy indexing, two log-sum-exps) it took 0.25-0.3 ms of a 1 ms
real-time iteration (measured on ``scenarios/aisle_crossing.yaml``); the loop takes microseconds. The array forms
it must equal are :func:`stack.control.prediction.nearest_discs` and :func:`stack.optim.blocks.soft_min_np`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _soft_min2(a, b, sharpness):  # pragma: no cover - compiled
    """``soft_min_np([a, b])``: shifted by the smaller, so it never overflows."""
    m = min(a, b)
    return m - math.log(math.exp(-sharpness * (a - m)) + math.exp(-sharpness * (b - m))) / sharpness


@njit(cache=True)
def nearest_joined_into(gaps, discs, static, sharpness, far, kept, rows):  # pragma: no cover - compiled
    """For stages and bodies ``gaps[T, 2, S]`` to discs ``discs[T, S, 3]``: the ``K`` nearest discs into
    ``kept[T, 2, K, 3]`` (padded with discs ``far`` away of no reach when ``S < K``), and the row at the guess into
    ``rows[T, 2]``: the soft-min of ``static[T, 2]`` and the soft-min of the kept gaps."""
    n_t, n_s, count = gaps.shape[0], gaps.shape[2], kept.shape[2]
    taken, values = np.zeros(n_s, dtype=np.bool_), np.empty(count)
    for t in range(n_t):
        for body in range(2):
            for j in range(n_s):
                taken[j] = False
            least, total = far, 0.0
            for k in range(count):
                best = -1
                for j in range(n_s):
                    if not taken[j] and (best < 0 or gaps[t, body, j] < gaps[t, body, best]):
                        best = j
                if best < 0:
                    kept[t, body, k, 0], kept[t, body, k, 1], kept[t, body, k, 2] = far, far, 0.0
                    values[k] = far
                    continue
                taken[best] = True
                kept[t, body, k, 0], kept[t, body, k, 1] = discs[t, best, 0], discs[t, best, 1]
                kept[t, body, k, 2] = discs[t, best, 2]
                values[k] = gaps[t, body, best]
                least = min(least, values[k])
            for k in range(count):
                total += math.exp(-sharpness * (values[k] - least))
            moving = least - math.log(total) / sharpness
            rows[t, body] = _soft_min2(static[t, body], moving, sharpness)
