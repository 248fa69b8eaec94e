"""Node expansion for Hybrid A*: roll out a node's primitives and veto the ones the safety checks refuse."""

from __future__ import annotations

from typing import Iterator

import numpy as np

from stack.core.config import PlannerConfig
from stack.core.vehicle import VehicleParams
from stack.planning.assemble import ExploredLog
from stack.planning.primitives import Rollout, forward_rollout, reverse_rollout, virtual_steer_set
from stack.planning.drive_kernel import DriveKernel, ForwardKernel, SearchKernels
from stack.planning.safety import SafetyChecker


def primitive_steps(cfg: PlannerConfig) -> int:
    """Samples per primitive: ``step_length`` of trailer travel at ``speed``, at least one."""
    return max(1, int(round(cfg.step_length / (cfg.speed * cfg.sample_dt))))


def rollouts(x: np.ndarray, cfg: PlannerConfig, p: VehicleParams, kernel: DriveKernel | None = None,
             forward: ForwardKernel | None = None) -> Iterator[Rollout]:
    """The node's primitives: the reverse set over its admissible virtual steers, then forward ones if allowed.

    ``kernel`` (:func:`primitive_kernel`) rolls the reverse set out in one CasADi call, ``forward``
    (:func:`forward_kernel`) the forward set, the same numbers.
    """
    steps = primitive_steps(cfg)
    if kernel is not None and kernel.width == cfg.primitives:
        roll = kernel.node_primitives(x, cfg.speed)  # the steer set found in the same call
    else:
        delta_t = virtual_steer_set(x[2] - x[3], cfg.primitives, p)
        roll = reverse_rollout(x, delta_t, cfg.speed, cfg.sample_dt, steps, p) if len(delta_t) > 0 else None
    if roll is not None:  # none where the hitch is past the band the car can realise
        yield roll
    if cfg.allow_forward:
        yield forward.primitives(x, cfg.speed) if forward is not None else \
            forward_rollout(x, cfg.primitives, cfg.speed, cfg.sample_dt, steps, p)


def primitive_kernel(cfg: PlannerConfig, p: VehicleParams, kernels: SearchKernels) -> DriveKernel:
    """The one-call (CasADi) rollout of a node's reverse primitives under ``cfg``."""
    return kernels.get(p, cfg.sample_dt, primitive_steps(cfg), cfg.primitives)


def forward_kernel(cfg: PlannerConfig, p: VehicleParams, kernels: SearchKernels) -> ForwardKernel:
    """The one-call (CasADi) rollout of a node's forward primitives under ``cfg``."""
    return kernels.forward(p, cfg.sample_dt, primitive_steps(cfg), cfg.primitives)


def expand(x: np.ndarray, cfg: PlannerConfig, p: VehicleParams, safety: SafetyChecker,
           log: ExploredLog, kernel: DriveKernel | None = None,
           forward: ForwardKernel | None = None) -> Iterator[tuple[Rollout, np.ndarray]]:
    """The admissible branches out of state ``x``, one gear at a time (reverse first), each gear only when asked.

    Each gear's admissible branches come as a :class:`Rollout` of those alone (so ``feasible`` is all True),
    with the estimate of their clearance ``[P]`` (:meth:`SafetyChecker.screen`). A branch is admissible when
    its front steer stayed realisable and every sample after the first passes the safety checks; every
    simulated branch goes to ``log``, the refused ones marked. A search that stops at a reverse child never
    simulates (or logs) the forward gear.
    """
    for roll in rollouts(x, cfg, p, kernel, forward):
        if len(roll.steer) == 0:
            continue
        if roll.feasible.all():  # the common case: screened as it is, no copies
            ok, clearance = safety.screen(roll.x[:, 1:])
        else:
            ok = roll.feasible.copy()
            safe, screened = safety.screen(roll.x[ok, 1:])
            ok[ok] = safe
            clearance = np.full(len(ok), -np.inf)
            clearance[roll.feasible] = screened
        log.add(roll.x, ~ok)
        if ok.all():
            yield roll, clearance
        elif ok.any():
            yield Rollout(roll.x[ok], roll.u[ok], roll.steer[ok], roll.gear[ok], roll.feasible[ok]), clearance[ok]
