"""A CasADi function called through its zero-copy buffer: numpy in, numpy out, no DM conversions.

The search calls small functions thousands of times; converting numpy arrays to DM and back cost 75 us of
the 140 us of a node's rollout call (measured on the 7-primitive drive kernel; 43 us through the buffer).
"""

from __future__ import annotations

import casadi as ca
import numpy as np


class BufferedFunction:
    """``function`` evaluated in place: every input and output is a flat float array in CasADi's column-major
    order (a ``[rows, cols]`` argument is a C-ordered ``[cols, rows]`` numpy array, raveled).

    It owns one set of buffers, so it is not re-entrant: one caller at a time (one per search).
    """

    def __init__(self, function: ca.Function) -> None:
        for i in range(function.n_in()):
            if function.nnz_in(i) != function.numel_in(i):
                raise ValueError(f"{function.name()}: input {i} is sparse; a buffered call takes dense arguments")
        self.function = function
        self._args = [np.zeros(function.nnz_in(i)) for i in range(function.n_in())]
        self._res = [np.zeros(function.nnz_out(i)) for i in range(function.n_out())]
        self._buffer, self._evaluate = function.buffer()
        for i, a in enumerate(self._args):
            self._buffer.set_arg(i, memoryview(a))
        for i, r in enumerate(self._res):
            self._buffer.set_res(i, memoryview(r))

    def __call__(self, *args) -> list[np.ndarray]:
        """The outputs (fresh arrays) for the inputs ``args`` (each any array with the input's number of values,
        in column-major order when raveled C-wise)."""
        if len(args) != len(self._args):
            raise TypeError(f"{self.function.name()} takes {len(self._args)} inputs, not {len(args)}")
        for dst, src in zip(self._args, args):
            dst[:] = np.ravel(src)
        self._evaluate()
        return [r.copy() for r in self._res]
