"""The search loop (stack.planning.search) on toy spaces: queue order, closed set, cost-to-come pruning,
the stop test, an empty queue, the goal connection and the goal test."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import pytest

from stack.planning.search import Budget, best_first


@dataclass(frozen=True, slots=True)
class Toy:
    """A node on the integer line."""

    state: int
    parent: int
    g: float


@dataclass
class Line:
    """Walk the integers 0..size-1 in unit steps towards ``goal``; records what the loop asked."""

    goal: int
    size: int = 10
    closed_set: bool = True
    connect_at: int | None = None
    held_at: tuple[int, float] | None = None
    """(state, cost): a connection found from that state is held back until a pop of at least that priority."""
    expanded: list = field(default_factory=list)
    tested: list = field(default_factory=list)
    settled: list = field(default_factory=list)
    holding: bool = False

    def key(self, node):
        return node.state if self.closed_set else None

    def connect(self, nodes, idx, expansions):
        self.expanded.append((nodes[idx].state, expansions))
        if self.held_at is not None and nodes[idx].state == self.held_at[0]:
            self.holding = True
        return ("shot", nodes[idx].state) if nodes[idx].state == self.connect_at else None

    def settle(self, priority, expansions):
        self.settled.append(priority)
        if self.holding and priority >= self.held_at[1]:
            return ("held", self.held_at[0])
        return None

    def children(self, nodes, idx):
        n = nodes[idx]
        for s in (n.state - 1, n.state + 1):
            if 0 <= s < self.size:
                yield Toy(s, idx, n.g + 1.0), n.g + 1.0 + abs(self.goal - s)

    def arrive(self, nodes, child):
        self.tested.append(child.state)
        return ("path", child.state) if child.state == self.goal else None


def _budget(n: int = 1000, seconds: float = 1e9, clock=lambda: 0.0) -> Budget:
    return Budget(n, seconds, clock, 0.0)


def test_finds_the_goal_expanding_only_towards_it():
    space = Line(goal=6)
    end = best_first(space, Toy(2, -1, 0.0), 4.0, _budget())
    assert (end.reason, end.path) == ("found", ("path", 6))
    # A* with an exact heuristic on a line: 2, 3, 4, 5 are expanded, and 6 is found as 5's child.
    assert [s for s, _ in space.expanded] == [2, 3, 4, 5]
    assert end.expansions == 4 and [e for _, e in space.expanded] == [1, 2, 3, 4]


def test_closed_cells_are_never_expanded_twice_and_costlier_duplicates_are_not_pushed():
    space = Line(goal=99)  # never reached: the queue runs empty
    end = best_first(space, Toy(5, -1, 0.0), 0.0, _budget())
    assert end.reason == "unreachable" and end.path is None
    states = [s for s, _ in space.expanded]
    assert sorted(states) == list(range(10)) and end.expansions == 10  # each cell once
    # Children back towards the start reach cells already closed or held cheaper: never pushed again, so
    # the goal test saw each cell once (the start's cell is never tested: it is not a child).
    assert sorted(space.tested) == [s for s in range(10) if s != 5]


def test_without_a_closed_set_cells_are_expanded_again():
    space = Line(goal=99, size=3, closed_set=False)
    end = best_first(space, Toy(1, -1, 0.0), 0.0, _budget(n=12))
    assert end.reason == "budget" and end.expansions == 12
    assert len(set(s for s, _ in space.expanded)) < len(space.expanded)  # the paper's search revisits


def test_the_node_budget_stops_before_the_next_pop():
    space = Line(goal=9)
    end = best_first(space, Toy(0, -1, 0.0), 9.0, _budget(n=3))
    assert (end.reason, end.expansions, end.path) == ("budget", 3, None)
    assert len(space.expanded) == 3


def test_the_time_budget_reads_the_injected_clock():
    ticks = itertools.count()
    space = Line(goal=9)
    end = best_first(space, Toy(0, -1, 0.0), 9.0, _budget(seconds=2.5, clock=lambda: float(next(ticks))))
    assert end.reason == "budget" and end.expansions == 3  # readings 0, 1, 2 pass; 3 > 2.5 stops


def test_a_goal_connection_ends_the_search_before_the_children():
    space = Line(goal=9, connect_at=3)
    end = best_first(space, Toy(0, -1, 0.0), 9.0, _budget())
    assert (end.reason, end.path, end.expansions) == ("found", ("shot", 3), 4)
    assert 4 not in space.tested  # 3's children were never generated


@pytest.mark.parametrize("start", [0, 9])
def test_the_start_itself_is_only_a_goal_through_the_connection(start):
    """The goal test runs on children; a start on the goal is caught by the connection at expansion 1."""
    space = Line(goal=start, connect_at=start)
    end = best_first(space, Toy(start, -1, 0.0), 0.0, _budget())
    assert (end.path, end.expansions, space.tested) == (("shot", start), 1, [])


def test_a_held_path_is_returned_at_the_first_pop_whose_priority_reaches_its_cost():
    space = Line(goal=99, held_at=(3, 6.5))  # the goal is off the line: only the held path ends the search
    end = best_first(space, Toy(0, -1, 0.0), 0.0, _budget())
    assert (end.reason, end.path) == ("found", ("held", 3))
    # Priorities along the line are g + |99 - s| >= 96: the pop right after the hold settles it.
    assert end.expansions == 4 and space.settled[-1] >= 6.5


def test_a_held_path_ends_a_search_that_would_run_out_of_budget_or_queue():
    budget_space = Line(goal=99, held_at=(2, math.inf))
    end = best_first(budget_space, Toy(0, -1, 0.0), 0.0, _budget(n=5))
    assert (end.reason, end.path, end.expansions) == ("found", ("held", 2), 5)
    assert budget_space.settled[-1] == math.inf
    queue_space = Line(goal=99, size=4, held_at=(2, math.inf))
    end = best_first(queue_space, Toy(0, -1, 0.0), 0.0, _budget())
    assert (end.reason, end.path, end.expansions) == ("found", ("held", 2), 4)


def test_without_a_held_path_budget_and_empty_queue_end_as_before():
    end = best_first(Line(goal=99, size=4), Toy(0, -1, 0.0), 0.0, _budget())
    assert (end.reason, end.path) == ("unreachable", None)


def test_a_search_stopped_by_its_budget_goes_on_where_it_stopped():
    from stack.planning.search import BestFirst

    whole, parts = Line(goal=8), Line(goal=8)
    end = best_first(whole, Toy(0, -1, 0.0), 8.0, _budget())
    search = BestFirst(parts, Toy(0, -1, 0.0), 8.0)
    assert search.run(_budget(n=3)).reason == "budget"
    resumed = search.run(_budget())  # the budget counts from the search's start
    assert (resumed.path, resumed.expansions) == (end.path, end.expansions)
    assert parts.expanded == whole.expanded  # nothing expanded twice, nothing skipped
