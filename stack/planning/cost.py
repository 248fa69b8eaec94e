"""Hybrid A*'s cost: what a branch adds to the cost-to-come, and the queue priority.

The cost of one branch is written once, as a compiled (numba) function of numbers
(:func:`branch_cost`), so the search's fused scoring of a node's children
(:mod:`~stack.planning.score_kernel`) and the array functions here compute the same thing.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from stack.core.config import PlannerConfig

COST_WEIGHTS = ("step_length", "forward_penalty", "steer_penalty", "steer_change_penalty", "gear_change_penalty",
                "clearance_target", "clearance_weight")
"""The planner settings the cost reads, in the order of :func:`cost_weights`."""


def cost_weights(cfg: PlannerConfig) -> np.ndarray:
    """``cfg``'s :data:`COST_WEIGHTS` as one array, for the compiled functions."""
    return np.array([float(getattr(cfg, name)) for name in COST_WEIGHTS])


@njit(cache=True)
def proximity_of(clearance, w):  # pragma: no cover - compiled
    """What a branch with side ``clearance`` [m] pays, under weights ``w`` (:func:`cost_weights`)."""
    if w[5] <= 0.0:
        return 0.0
    short = min(max(1.0 - clearance / w[5], 0.0), 1.0)
    return w[6] * w[0] * short**2


@njit(cache=True)
def branch_cost(parent_g, parent_gear, parent_steer, steer, gear, clearance, w):  # pragma: no cover - compiled
    """The cost to come of a branch ``(steer, gear)`` with side ``clearance`` out of a node with ``parent_*``."""
    g = parent_g + w[0] * (w[1] if gear > 0 else 1.0)
    g = g + w[2] * abs(steer) * w[0]
    if parent_gear != 0:
        g = g + (w[3] * abs(steer - parent_steer) if gear == parent_gear else w[4])
    return g + proximity_of(clearance, w)


@njit(cache=True)
def _costs(parent_g, parent_gear, parent_steer, steer, gear, w):  # pragma: no cover - compiled
    return np.array([branch_cost(parent_g, parent_gear, parent_steer, steer[k], gear[k], np.inf, w)
                     for k in range(steer.shape[0])])


def cost_to_come(parent_g: float, parent_gear: int, parent_steer: float, steer: np.ndarray, gear: np.ndarray,
                 cfg: PlannerConfig) -> np.ndarray:
    """The cost to come [m-equivalent] of each branch ``(steer[K], gear[K])`` out of a node with ``parent_*``,
    before :func:`proximity_cost`.

    Travel (``step_length``, times ``forward_penalty`` forward), a steering term per metre, and either the
    change of steer within a gear or ``gear_change_penalty`` at a change of gear (neither from the start,
    whose gear is 0).
    """
    return _costs(float(parent_g), int(parent_gear), float(parent_steer), np.asarray(steer, dtype=float),
                  np.asarray(gear, dtype=np.int64), cost_weights(cfg))


def priority(g: float, h: float, cfg: PlannerConfig) -> float:
    """The queue key: cost to come plus the inflated cost-to-go."""
    return g + cfg.heuristic_weight * h


def proximity_cost(clearance: np.ndarray, cfg: PlannerConfig) -> np.ndarray:
    """What a branch pays for passing closer than ``clearance_target`` to the map [m-equivalent].

    Zero at or beyond the target, rising quadratically to ``clearance_weight`` per metre of travel at contact:
    the search keeps the target where there is room and gives it up, at a price, where there is none.
    """
    w = cost_weights(cfg)
    return np.array([proximity_of(float(c), w) for c in np.ravel(clearance)]).reshape(np.shape(clearance))
