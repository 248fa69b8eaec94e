"""Hybrid A*'s cost: what a branch adds to the cost-to-come, and the queue priority."""

from __future__ import annotations

import numpy as np

from stack.core.config import PlannerConfig


def cost_to_come(parent_g: float, parent_gear: int, parent_steer: float, steer: np.ndarray, gear: np.ndarray,
                 cfg: PlannerConfig) -> np.ndarray:
    """The cost to come [m-equivalent] of each branch ``(steer[K], gear[K])`` out of a node with ``parent_*``.

    Travel (``step_length``, times ``forward_penalty`` forward), a steering term per metre, and either the
    change of steer within a gear or ``gear_change_penalty`` at a change of gear (neither from the start,
    whose gear is 0).
    """
    g = parent_g + cfg.step_length * np.where(gear > 0, cfg.forward_penalty, 1.0)
    g = g + cfg.steer_penalty * np.abs(steer) * cfg.step_length
    if parent_gear == 0:
        return g
    return g + np.where(gear == parent_gear, cfg.steer_change_penalty * np.abs(steer - parent_steer),
                        cfg.gear_change_penalty)


def priority(g: float, h: float, cfg: PlannerConfig) -> float:
    """The queue key: cost to come plus the inflated cost-to-go."""
    return g + cfg.heuristic_weight * h


def proximity_cost(clearance: np.ndarray, cfg: PlannerConfig) -> np.ndarray:
    """What a branch pays for passing closer than ``clearance_target`` to the map [m-equivalent].

    Zero at or beyond the target, rising quadratically to ``clearance_weight`` per metre of travel at contact:
    the search keeps the target where there is room and gives it up, at a price, where there is none.
    """
    if cfg.clearance_target <= 0.0:
        return np.zeros_like(clearance)
    short = np.clip(1.0 - clearance / cfg.clearance_target, 0.0, 1.0)
    return cfg.clearance_weight * cfg.step_length * short**2
