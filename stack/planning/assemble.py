"""Pieces every search shares: the explored-tree log and turning a node chain into a sampled Plan."""

from __future__ import annotations

import numpy as np

from stack.core.kinematics import trailer_axle
from stack.core.plan import ExploredTree, Plan, PlanStats
from stack.core.vehicle import VehicleParams


class ExploredLog:
    """Collects simulated primitives during one search (local to that search, never shared)."""

    def __init__(self):
        self._trailer: list[np.ndarray] = []
        self._rear: list[np.ndarray] = []
        self._hit: list[np.ndarray] = []
        self.count = 0

    def add(self, traj: np.ndarray, hit: np.ndarray, p: VehicleParams) -> None:
        """Record primitives ``traj[P, S, 4]`` and whether each was rejected."""
        self._trailer.append(trailer_axle(traj, p).astype(np.float32))
        self._rear.append(traj[..., :2].astype(np.float32))
        self._hit.append(np.asarray(hit, dtype=bool))
        self.count += len(hit)

    def tree(self) -> ExploredTree:
        """Everything recorded so far, primitives resampled to a common length."""
        if not self._trailer:
            empty = np.zeros((0, 2, 2), dtype=np.float32)
            return ExploredTree(empty, empty, np.zeros(0, dtype=bool))
        s = max(a.shape[1] for a in self._trailer)

        def pad(arrs):
            return np.concatenate([a if a.shape[1] == s else np.concatenate(
                (a, np.repeat(a[:, -1:], s - a.shape[1], axis=1)), axis=1) for a in arrs])

        return ExploredTree(pad(self._trailer), pad(self._rear), np.concatenate(self._hit))


def assemble_plan(entries, last: int, dt: float, explored: ExploredTree, stats: PlanStats) -> Plan:
    """Walk parents from ``entries[last]`` and join the branches into one sampled path.

    Each entry needs ``parent``, ``branch[S, 4]`` (first row the parent's end) and ``inputs`` (one
    ``(v_r, delta_f)`` held over the branch, or ``[S-1, 2]`` per sample).
    """
    chain = []
    i = last
    while entries[i].parent >= 0:
        chain.append(entries[i])
        i = entries[i].parent
    chain.reverse()
    xs = [entries[i].state[None, :]]
    us = []
    for e in chain:
        n = len(e.branch) - 1
        xs.append(e.branch[1:])
        us.append(np.broadcast_to(e.inputs, (n, 2)))
    x = np.concatenate(xs)
    last_u = us[-1][-1] if us else np.zeros(2)
    u = np.concatenate(us + [np.array([[0.0, last_u[1]]])]) if us else np.zeros((1, 2))
    gear = np.sign(u[:, 0]).astype(np.int8)
    t = np.arange(len(x)) * dt
    for a in (t, x, u, gear):
        a.setflags(write=False)
    return Plan(t, x, u, gear, explored, stats)
