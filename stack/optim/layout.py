"""Named blocks of a flat vector (a parameter vector, say): declared once, packed by slicing, viewed symbolically."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class Block:
    """One named block of a flat vector."""

    name: str
    """What it holds."""
    offset: int
    """Index of its first element."""
    shape: tuple[int, ...]
    """Its array shape; stored row-major (stage-major for ``[stages, size]`` blocks)."""

    @property
    def size(self) -> int:
        """Number of elements."""
        return math.prod(self.shape)

    @property
    def slice(self) -> slice:
        """Its place in the vector."""
        return slice(self.offset, self.offset + self.size)


@dataclass(frozen=True, slots=True)
class BlockLayout:
    """Blocks laid end to end in declaration order."""

    blocks: tuple[Block, ...]
    """The blocks."""

    @staticmethod
    def of(*declared: tuple[str, tuple[int, ...]]) -> "BlockLayout":
        """Lay out ``(name, shape)`` pairs one after another (a zero-size block is allowed and takes no room)."""
        blocks, offset = [], 0
        for name, shape in declared:
            blocks.append(Block(name, offset, tuple(int(s) for s in shape)))
            offset += blocks[-1].size
        return BlockLayout(tuple(blocks))

    @property
    def size(self) -> int:
        """Length of the vector."""
        return self.blocks[-1].offset + self.blocks[-1].size if self.blocks else 0

    def __getitem__(self, name: str) -> Block:
        for b in self.blocks:
            if b.name == name:
                return b
        raise KeyError(f"no block {name!r}; blocks: {', '.join(b.name for b in self.blocks)}")

    def __contains__(self, name: str) -> bool:
        return any(b.name == name for b in self.blocks)

    def pack(self, **values) -> np.ndarray:
        """The vector with every block filled from ``values`` (each of its block's shape or broadcastable to it)."""
        missing = {b.name for b in self.blocks if b.size} - set(values)
        if missing:
            raise KeyError(f"no values for {', '.join(sorted(missing))}")
        out = np.empty(self.size)
        for b in self.blocks:
            if b.size:
                out[b.slice] = np.broadcast_to(np.asarray(values[b.name], dtype=float), b.shape).reshape(-1)
        return out

    def view(self, vector, name: str):
        """Block ``name`` of a CasADi vector as a matrix whose column ``k`` is row ``k`` of the block's array.

        A ``[stages, size]`` block becomes ``size x stages`` (column k = stage k); a 1-D block a column.
        """
        import casadi as ca

        b = self[name]
        rows = b.shape[-1] if b.shape else 1
        if b.size == 0:
            raise ValueError(f"block {name!r} is empty: there is nothing to view")
        return ca.reshape(vector[b.slice], rows, b.size // rows)
