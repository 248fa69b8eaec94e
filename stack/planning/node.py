"""Hybrid A*'s node type and the closed-set cell it falls in."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from stack.core.config import PlannerConfig
from stack.core.footprint_kernels import trailer_axle_of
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
    """The closed-set cell of ``state`` (:func:`cell_of`)."""
    in_goal: bool = False
    """Whether the trailer of ``state`` is inside the tightened goal region."""


@njit(cache=True)
def cell_of(x_r, y_r, psi1, psi2, hitch_offset, trailer_wheelbase, resolutions):  # pragma: no cover - compiled
    """The closed-set cell of one state on numbers: trailer axle position, trailer yaw and hitch angle, each
    wrapped to [-pi, pi), binned at ``resolutions = (xy, yaw, hitch)``."""
    tx, ty = trailer_axle_of(x_r, y_r, psi1, psi2, hitch_offset, trailer_wheelbase)
    yaw = (psi2 + math.pi) % (2.0 * math.pi) - math.pi
    hitch = (psi1 - psi2 + math.pi) % (2.0 * math.pi) - math.pi
    return (math.floor(tx / resolutions[0]), math.floor(ty / resolutions[0]), math.floor(yaw / resolutions[1]),
            math.floor(hitch / resolutions[2]))


@njit(cache=True)
def _cells(x, hitch_offset, trailer_wheelbase, resolutions):  # pragma: no cover - compiled
    return [cell_of(x[k, 0], x[k, 1], x[k, 2], x[k, 3], hitch_offset, trailer_wheelbase, resolutions)
            for k in range(x.shape[0])]


def cell_resolutions(cfg: PlannerConfig) -> np.ndarray:
    """The closed set's bin sizes ``(xy [m], yaw [rad], hitch [rad])``."""
    return np.array([cfg.xy_resolution, cfg.yaw_resolution, cfg.hitch_resolution])


def cell_keys(x: np.ndarray, cfg: PlannerConfig, p: VehicleParams) -> list[tuple[int, int, int, int]]:
    """The closed-set cells (:func:`cell_of`) of states ``x[K, 4]``."""
    return _cells(np.asarray(x, dtype=float).reshape(-1, 4), p.hitch_offset, p.trailer_wheelbase,
                  cell_resolutions(cfg))


def cell_key(x: np.ndarray, cfg: PlannerConfig, p: VehicleParams) -> tuple[int, int, int, int]:
    """The closed-set cell of one state ``x[4]`` (:func:`cell_of`)."""
    return cell_keys(x, cfg, p)[0]
