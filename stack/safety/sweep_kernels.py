"""The safety layer's per-tick bound in a compiled loop: how far any body point moves along the sweep's paths.

In numpy the bound is a dozen array operations on a few dozen states, each costing more to set up than to do;
most ticks end with it, so it is one compiled loop (numba, as :mod:`stack.core.footprint_kernels`).
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def _moved(a, b, hitch_offset, car_reach, trailer_reach):  # pragma: no cover - compiled
    """:func:`stack.safety.sweep.displacement` of one pair of states."""
    t1 = abs((b[2] - a[2] + math.pi) % (2.0 * math.pi) - math.pi)
    t2 = abs((b[3] - a[3] + math.pi) % (2.0 * math.pi) - math.pi)
    dx, dy = b[0] - a[0], b[1] - a[1]
    car = math.hypot(dx, dy) + t1 * car_reach
    hx = dx - hitch_offset * (math.cos(b[2]) - math.cos(a[2]))
    hy = dy - hitch_offset * (math.sin(b[2]) - math.sin(a[2]))
    return max(car, math.hypot(hx, hy) + t2 * trailer_reach)


@njit(cache=True)
def moved_along(x0, held, intent, distance, hitch_offset, car_reach, trailer_reach):  # pragma: no cover - compiled
    """How far any body point may move from where it is at ``x0[4]``, at most: over the states ``held[M, 4]``,
    and over the path ``intent[N, 4]`` until it has covered ``distance`` of rear-axle travel (plus one step, since
    the sweep interpolates between its states); ``intent`` may be empty."""
    most = 0.0
    for i in range(held.shape[0]):
        most = max(most, _moved(x0, held[i], hitch_offset, car_reach, trailer_reach))
    travel, step = 0.0, 0.0
    far = 0.0
    for i in range(1, intent.shape[0]):
        far = max(far, _moved(x0, intent[i], hitch_offset, car_reach, trailer_reach))
        step = max(step, _moved(intent[i - 1], intent[i], hitch_offset, car_reach, trailer_reach))
        travel += math.hypot(intent[i, 0] - intent[i - 1, 0], intent[i, 1] - intent[i - 1, 1])
        if travel >= distance:
            break
    return max(most, far + step)
