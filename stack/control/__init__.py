"""Controllers that share the :class:`stack.core.records.Controller` interface: open-loop replay and NMPC."""

from stack.control.nmpc import NmpcTracker, TrackerProblem, build_tracker_problem
from stack.control.replay import OpenLoopReplay
from stack.control.solvers import SOLVERS

__all__ = ["NmpcTracker", "OpenLoopReplay", "SOLVERS", "TrackerProblem", "build_tracker_problem"]
