"""A CasADi function called through its zero-copy buffer: numpy in, numpy out, no DM conversions.

The search calls small functions thousands of times; converting numpy arrays to DM and back cost 75 us of
the 140 us of a node's rollout call (measured on the 7-primitive drive kernel; 43 us through the buffer).
The NMPC's real-time iteration calls its QP data and its QP solver once per step: through a plain call the
conversions of their sparse matrices cost ten times the generated code's evaluation (measured, 390 vs 35 us).
"""

from __future__ import annotations

import casadi as ca
import numpy as np


class BufferedFunction:
    """``function`` evaluated in place: every input and output is a flat float array in CasADi's column-major
    order (a ``[rows, cols]`` argument is a C-ordered ``[cols, rows]`` numpy array, raveled).

    With ``nonzeros`` every input and output is its structural nonzeros in CasADi's order instead, so sparse
    inputs are allowed (pass another function's sparse output as it came); without it a sparse input is
    refused, since a dense array would silently land in the wrong places. Outputs are always nonzeros (for a
    dense output that is every entry).

    ``bound`` fills the function's last inputs once (a kernel's rig vector and period, say): a call then passes
    only the ones before them.

    It owns one set of buffers and one evaluation memory, so it is not re-entrant: one caller at a time (one
    per search, one per solver backend). A failed evaluation raises ``RuntimeError`` as a plain call does.
    """

    def __init__(self, function: ca.Function, *, nonzeros: bool = False, bound: tuple = ()) -> None:
        if not nonzeros:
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
        free = len(self._args) - len(bound)
        if free < 0:
            raise ValueError(f"{function.name()} has {len(self._args)} inputs, fewer than the {len(bound)} bound")
        for dst, src in zip(self._args[free:], bound):
            dst[:] = np.ravel(src)
        self._free = self._args[:free]

    def __call__(self, *args) -> list[np.ndarray]:
        """The outputs (fresh arrays) for the inputs ``args`` (each any array with the input's number of values,
        in column-major order when raveled C-wise), the bound ones left out."""
        if len(args) != len(self._free):
            raise TypeError(f"{self.function.name()} takes {len(self._free)} inputs, not {len(args)}")
        for dst, src in zip(self._free, args):
            dst[:] = np.ravel(src)
        self._evaluate()
        return [r.copy() for r in self._res]

    def stats(self) -> dict:
        """The statistics of the last evaluation (a solver's return status, say), as ``Function.stats`` gives
        them for a plain call."""
        return self._buffer.stats()


class FreshBufferCall:
    """:class:`BufferedFunction`'s interface (nonzeros in, nonzeros out, ``stats``) through a fresh buffer per call.

    For functions whose repeated evaluation through one buffer is not to be trusted: CasADi 3.8's HPIPM
    interface returns a wrong solution from the second evaluation through the same buffer on (measured; a
    fresh buffer per call or a plain call is right). A fresh buffer is still cheaper than a plain call's DM
    conversions: the real-time iteration on HPIPM took 2.0-2.3 ms per step against 3.2-3.7 ms on
    ``scenarios/parallel.yaml``, the two interleaved (measured).
    """

    def __init__(self, function: ca.Function) -> None:
        self.function = function
        self._last: BufferedFunction | None = None

    def __call__(self, *args) -> list[np.ndarray]:
        """The outputs' nonzeros for the inputs' nonzeros ``args``."""
        self._last = BufferedFunction(self.function, nonzeros=True)
        return self._last(*args)

    def stats(self) -> dict:
        """The statistics of the last call (empty before the first)."""
        return self._last.stats() if self._last is not None else {}
