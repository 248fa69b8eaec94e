"""A stage-wise NLP builder: variables, constraint rows and least-squares residuals declared by name and stage.

Callers declare what each stage holds in the order a structure-exploiting solver wants it (stage k's state,
then its inputs, then its rows); the builder keeps the flat indices, so no offset is kept by hand.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np


@dataclass(frozen=True, slots=True)
class Nlp:
    """A built problem: ``min 0.5 |r(w, p)|^2 + c' w`` s.t. ``lbg <= g(w, p) <= ubg``, ``lbw <= w <= ubw``."""

    w: Any
    """Decision vector (casadi.SX)."""
    g: Any
    """Constraint rows (casadi.SX)."""
    residuals: Any
    """Least-squares residuals (casadi.SX)."""
    linear_cost: np.ndarray
    """``[n_w]`` linear cost coefficients."""
    lbw: np.ndarray
    """Lower variable bounds."""
    ubw: np.ndarray
    """Upper variable bounds."""
    lbg: np.ndarray
    """Lower row bounds."""
    ubg: np.ndarray
    """Upper row bounds."""
    variables: dict[str, np.ndarray]
    """Per variable name, ``[stages, size]`` indices into ``w`` (stages in declaration order)."""
    rows: dict[str, np.ndarray]
    """Per row name, ``[stages, size]`` indices into ``g``."""


class NlpBuilder:
    """Collects the problem while it is declared; :meth:`build` freezes it (one builder, one problem)."""

    def __init__(self) -> None:
        self._w: list = []
        self._g: list = []
        self._r: list = []
        self._wb: list[np.ndarray] = []  # rows of (lo, hi, cost) per variable element
        self._gb: list[np.ndarray] = []
        self._vars: dict[str, list[np.ndarray]] = {}
        self._rows: dict[str, list[np.ndarray]] = {}
        self._nw = 0
        self._ng = 0

    def variable(self, name: str, size: int, lo, hi, cost=0.0):
        """A new block of ``size`` variables (the next stage of ``name``) with bounds and a linear cost."""
        v = ca.SX.sym(f"{name}{len(self._vars.get(name, ()))}", size)
        self._w.append(v)
        self._wb.append(np.column_stack([np.broadcast_to(np.asarray(a, dtype=float), size) for a in (lo, hi, cost)]))
        self._vars.setdefault(name, []).append(np.arange(self._nw, self._nw + size))
        self._nw += size
        return v

    def rows(self, name: str, expr, lo, hi) -> None:
        """The next stage of row block ``name``: ``lo <= expr <= hi``."""
        size = expr.shape[0]
        self._g.append(expr)
        self._gb.append(np.column_stack([np.broadcast_to(np.asarray(a, dtype=float), size) for a in (lo, hi)]))
        self._rows.setdefault(name, []).append(np.arange(self._ng, self._ng + size))
        self._ng += size

    def residuals(self, *terms) -> None:
        """Least-squares residual terms (scalars or vectors)."""
        self._r.extend(terms)

    def build(self) -> Nlp:
        """The problem with read-only bounds and index maps."""
        wb, gb = np.concatenate(self._wb), np.concatenate(self._gb)
        arrays = [np.ascontiguousarray(a) for a in (wb[:, 2], wb[:, 0], wb[:, 1], gb[:, 0], gb[:, 1])]
        variables = {k: np.stack(v) for k, v in self._vars.items()}
        rows = {k: np.stack(v) for k, v in self._rows.items()}
        for a in [*arrays, *variables.values(), *rows.values()]:
            a.setflags(write=False)
        return Nlp(ca.vertcat(*self._w), ca.vertcat(*self._g), ca.vertcat(*self._r), *arrays, variables, rows)
