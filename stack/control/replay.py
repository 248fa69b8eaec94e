"""Open-loop replay: the plan's input history applied in time, blind to the measured state."""

from __future__ import annotations

import numpy as np

from stack.core.records import ControlOutput, Diagnostics
from stack.core.reference import Reference


class OpenLoopReplay:
    """Applies ``reference.input_at(t)``; the measurement is ignored, which is the point of the comparison."""

    def __init__(self, reference: Reference) -> None:
        self._reference = reference

    def step(self, t: float, measured: np.ndarray) -> ControlOutput:
        """The planned input held at ``t`` (zero speed after the plan ends)."""
        u = np.asarray(self._reference.input_at(t), dtype=float).reshape(2)
        return ControlOutput(u, Diagnostics())
