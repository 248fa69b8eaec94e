"""Pieces every search shares: the explored-tree log and turning a node chain into a sampled Plan."""

from __future__ import annotations

import numpy as np

from stack.core.kinematics import trailer_axle
from stack.core.plan import ExploredTree, Plan, PlanningFailed, PlanStats, gears_of
from stack.core.vehicle import VehicleParams


class ExploredLog:
    """Collects simulated primitives during one search (local to that search, never shared).

    It keeps the states as they come and finds the trailer axles once, in :meth:`tree`: a search adds a few
    branches at a time, thousands of times, and is over before anyone draws them.
    """

    def __init__(self, p: VehicleParams):
        self._p = p
        self._states: list[np.ndarray] = []
        self._hit: list[np.ndarray] = []
        self.count = 0

    def add(self, traj: np.ndarray, hit: np.ndarray) -> None:
        """Record primitives ``traj[P, S, 4]`` (not to be written to afterwards) and whether each was rejected."""
        self._states.append(traj)
        self._hit.append(np.asarray(hit, dtype=bool))
        self.count += len(hit)

    def tree(self) -> ExploredTree:
        """Everything recorded so far, primitives resampled to a common length."""
        if not self._states:
            empty = np.zeros((0, 2, 2), dtype=np.float32)
            return ExploredTree(empty, empty, np.zeros(0, dtype=bool))
        s = max(a.shape[1] for a in self._states)
        states = np.concatenate([a if a.shape[1] == s else np.concatenate(
            (a, np.repeat(a[:, -1:], s - a.shape[1], axis=1)), axis=1) for a in self._states])
        return ExploredTree(trailer_axle(states, self._p).astype(np.float32), states[..., :2].astype(np.float32),
                            np.concatenate(self._hit))


def join_branches(entries, tip) -> tuple[np.ndarray, np.ndarray]:
    """The sampled path ``(x[N, 4], u[N, 2])`` from the root of ``entries`` to ``tip``, joined branch by branch.

    ``tip`` and each entry need ``state``, ``parent`` (an index into ``entries``, -1 at the root),
    ``branch[S, 4]`` (first row the parent's end) and ``inputs`` (one ``(v_r, delta_f)`` held over the
    branch, or ``[S-1, 2]`` per sample); ``tip`` itself need not be in ``entries``. The last row of ``u``
    is at rest with the last steer.
    """
    chain = []
    node = tip
    while node.parent >= 0:
        chain.append(node)
        node = entries[node.parent]
    chain.reverse()
    xs = [node.state[None, :]]
    us = []
    for e in chain:
        xs.append(e.branch[1:])
        us.append(np.broadcast_to(e.inputs, (len(e.branch) - 1, 2)))
    x = np.concatenate(xs)
    if not us:
        return x, np.zeros((1, 2))
    return x, np.concatenate(us + [np.array([[0.0, us[-1][-1][1]]])])


def with_stops(path: tuple[np.ndarray, np.ndarray], dt: float,
               max_steer_rate: float) -> tuple[np.ndarray, np.ndarray]:
    """``path = (x[N, 4], u[N, 2])`` with the rig at rest at each change of gear, long enough for the steering to
    turn from the last leg's wheel angle to the next one's at ``max_steer_rate`` [rad/s] (one sample at least).

    The search turns back within a sample; a driver, the refinement and the tracker stop there, and the
    steer swings at a standstill.
    """
    x, u = path
    moving = gears_of(u[:, 0])
    cusps = [k for k in range(1, len(u)) if moving[k] != 0 and moving[k - 1] == -moving[k]]
    if not cusps:
        return path
    xs, us, last = [], [], 0
    for k in cusps:
        rest = max(1, int(np.ceil(abs(u[k, 1] - u[k - 1, 1]) / (max_steer_rate * dt) - 1e-9)))
        xs += [x[last:k], np.repeat(x[k:k + 1], rest, axis=0)]
        us += [u[last:k], np.tile([0.0, u[k, 1]], (rest, 1))]
        last = k
    return np.concatenate(xs + [x[last:]]), np.concatenate(us + [u[last:]])


def assemble_plan(path: tuple[np.ndarray, np.ndarray], dt: float, explored: ExploredTree, stats: PlanStats) -> Plan:
    """The read-only :class:`Plan` of a joined ``path = (x[N, 4], u[N, 2])`` sampled at ``dt``."""
    x, u = path
    gear = gears_of(u[:, 0])
    t = np.arange(len(x)) * dt
    for a in (t, x, u, gear):
        a.setflags(write=False)
    return Plan(t, x, u, gear, explored, stats)


def conclude(algorithm: str, end, dt: float, log: ExploredLog, elapsed: float) -> Plan:
    """The :class:`Plan` of a search that found a path; raises :class:`PlanningFailed` with the reason otherwise.

    ``end`` needs ``path`` (None when nothing was found), ``reason`` and ``expansions`` (a
    :class:`stack.planning.search.SearchEnd`); ``elapsed`` is the planning time [s].
    """
    stats = PlanStats(algorithm, end.reason, end.expansions, log.count, elapsed)
    if end.path is None:
        raise PlanningFailed(stats, log.tree())
    return assemble_plan(end.path, dt, log.tree(), stats)
