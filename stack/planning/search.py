"""The best-first search loop both planners run: the open queue, the closed set and the stop test, nothing else.

What a node is, how it expands (primitives and safety), what a move costs, when a node is a goal, how it connects
to the goal analytically and which found path it holds back for a while come from the planner through a
:class:`Space`, the way nav2's Smac planner keeps its loop apart from its node type, motion table, collision
checker and analytic expansion. A search can run in parts (:class:`BestFirst`), so a planner can pause it.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from typing import Callable, Hashable, Iterable, Protocol

import numpy as np

Path = tuple[np.ndarray, np.ndarray]
"""A sampled path ``(x[N, 4], u[N, 2])``, row k's inputs held from sample k to k + 1."""


class Space(Protocol):
    """The planner's side of the search: everything about nodes that the loop does not know."""

    def key(self, node) -> Hashable | None:
        """The node's closed-set cell, or None for a search without a closed set (every node is new)."""

    def connect(self, nodes: list, idx: int, expansions: int) -> Path | None:
        """The analytic expansion of the popped ``nodes[idx]`` (the ``expansions``-th): a path to the goal or None."""

    def children(self, nodes: list, idx: int) -> Iterable[tuple[object, float]]:
        """The expansion of ``nodes[idx]``: each admissible child with its queue priority."""

    def arrive(self, nodes: list, child) -> Path | None:
        """The goal test of a new ``child`` (already in ``nodes``): the path ending there, or None."""

    def settle(self, priority: float, expansions: int) -> Path | None:
        """A path the space holds back (a costly connection found earlier, while the search looks for a cheaper
        one) that the search is to return now, or None: asked with each node popped, of ``priority``, before it
        is expanded (the node is dropped when a path comes back), and with ``inf`` when the search stops at its
        budget or an empty queue; ``expansions`` so far."""


@dataclass(frozen=True, slots=True)
class Budget:
    """The stop test: a node budget and a wall-time budget on an injected clock."""

    max_expansions: int
    """Expansions after which the search stops."""
    time_budget: float
    """Seconds after ``t0`` after which the search stops [s]."""
    clock: Callable[[], float]
    """Time source [s]."""
    t0: float
    """When the search started, on ``clock`` [s]."""

    def spent(self, expansions: int) -> bool:
        """Whether the search must stop before its next pop."""
        return expansions >= self.max_expansions or self.clock() - self.t0 > self.time_budget


@dataclass(frozen=True, slots=True)
class SearchEnd:
    """How a search ended."""

    path: Path | None
    """The path found, or None."""
    reason: str
    """'found', 'budget' (the stop test) or 'unreachable' (the queue ran empty)."""
    expansions: int
    """Nodes expanded."""


class BestFirst:
    """One search's queue, closed set and count, run in one go or in parts (:meth:`run` again, with a larger
    budget, takes up where the budget stopped it)."""

    def __init__(self, space: Space, start, priority: float) -> None:
        self.space = space
        self.nodes, self.queue = [start], [(priority, 0)]
        self.closed: set = set()
        start_key = space.key(start)
        self.best_g = {} if start_key is None else {start_key: start.g}
        self.expansions = 0

    def run(self, budget: Budget) -> SearchEnd:
        """Pop the lowest priority, skip closed cells, try the goal connection, push the children that improve
        their cell's cost-to-come (``child.g``), and stop at a path, the budget or an empty queue; a path the space
        holds back (:meth:`Space.settle`) is returned when the space says so, and at the budget or an empty
        queue. ``budget`` counts this search's expansions from its start, not from this call; a search stopped
        by its budget goes on at the next call, unless the space handed over a held path then."""
        space, nodes, queue, closed, best_g = self.space, self.nodes, self.queue, self.closed, self.best_g
        while queue:
            if budget.spent(self.expansions):
                return _end(space.settle(math.inf, self.expansions), "budget", self.expansions)
            f, idx = heapq.heappop(queue)
            held = space.settle(f, self.expansions)
            if held is not None:
                return SearchEnd(held, "found", self.expansions)
            key = space.key(nodes[idx])
            if key is not None:
                if key in closed:
                    continue
                closed.add(key)
            self.expansions += 1
            path = space.connect(nodes, idx, self.expansions)
            if path is not None:
                return SearchEnd(path, "found", self.expansions)
            for child, f in space.children(nodes, idx):
                ckey = space.key(child)
                if ckey is not None:
                    if ckey in closed or best_g.get(ckey, math.inf) <= child.g:
                        continue
                    best_g[ckey] = child.g
                nodes.append(child)
                path = space.arrive(nodes, child)
                if path is not None:
                    return SearchEnd(path, "found", self.expansions)
                heapq.heappush(queue, (f, len(nodes) - 1))
        return _end(space.settle(math.inf, self.expansions), "unreachable", self.expansions)


def best_first(space: Space, start, priority: float, budget: Budget) -> SearchEnd:
    """:meth:`BestFirst.run` of a new search from ``start`` (queued at ``priority``) within ``budget``."""
    return BestFirst(space, start, priority).run(budget)


def _end(held: Path | None, reason: str, expansions: int) -> SearchEnd:
    """The end of a search stopped for ``reason``: the path held back, if the space has one."""
    return SearchEnd(held, "found", expansions) if held is not None else SearchEnd(None, reason, expansions)
