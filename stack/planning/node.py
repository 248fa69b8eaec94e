"""Hybrid A*'s node type and the closed-set cell it falls in."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stack.core.angles import wrap_angle
from stack.core.config import PlannerConfig
from stack.core.kinematics import trailer_axle_xy
from stack.core.vehicle import VehicleParams


@dataclass(frozen=True, slots=True)
class Node:
    """A search node: the state at the end of the branch that reached it."""

    state: np.ndarray
    """(x_r, y_r, psi1, psi2) at the node."""
    parent: int
    """Index of the parent node, -1 at the start."""
    g: float
    """Cost to come [m-equivalent]."""
    steer: float
    """Steering parameter of the branch (virtual steer in reverse, front steer forward) [rad]."""
    gear: int
    """-1 reverse, +1 forward, 0 at the start."""
    branch: np.ndarray
    """``[S + 1, 4]`` states of the branch, row 0 the parent's state."""
    inputs: np.ndarray
    """``[S, 2]`` inputs held over each sample of the branch."""
    cell: tuple[int, int, int, int]
    """The closed-set cell of ``state`` (:func:`cell_keys`)."""


def cell_keys(x: np.ndarray, cfg: PlannerConfig, p: VehicleParams) -> list[tuple[int, int, int, int]]:
    """The closed-set cells of states ``x[K, 4]``: trailer axle position, trailer yaw and hitch angle, binned.

    All of a node's children at once: the search asks this of every child, and numpy's per-call overhead on
    four numbers was ten times the arithmetic (measured).
    """
    tx, ty = trailer_axle_xy(x[:, 0], x[:, 1], x[:, 2], x[:, 3], p)
    bins = np.floor(np.stack((tx / cfg.xy_resolution, ty / cfg.xy_resolution,
                              wrap_angle(x[:, 3]) / cfg.yaw_resolution,
                              wrap_angle(x[:, 2] - x[:, 3]) / cfg.hitch_resolution), axis=-1)).astype(np.int64)
    return [tuple(row) for row in bins.tolist()]


def cell_key(x: np.ndarray, cfg: PlannerConfig, p: VehicleParams) -> tuple[int, int, int, int]:
    """The closed-set cell of one state ``x[4]`` (:func:`cell_keys`)."""
    return cell_keys(np.asarray(x, dtype=float)[None], cfg, p)[0]
