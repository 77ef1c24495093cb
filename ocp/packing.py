"""Decision vectors built and unpacked by name: a tiny ``struct``-like helper.

Entries are declared first (name, shape), then one symbol of the whole length is made and
sliced, because an MX function input must be one purely symbolic vector. Matrices are
stored column-major, like CasADi's ``reshape``.
"""
from __future__ import annotations

import casadi as ca
import numpy as np


class NamedVector:
    """An ordered layout of named blocks (scalars, vectors or matrices) in one flat vector.

    Examples
    --------
    >>> w = NamedVector("w")
    >>> w.add("X", (6, 20)); w.add("k_s")
    >>> sym = w.symbols(ca.SX)       # dict name -> SX block of the declared shape
    >>> w.pack({"k_s": 30.0})        # flat numpy vector, undeclared names at `fill`
    """

    def __init__(self, name: str = "w"):
        self.name = name
        self._entries: dict[str, tuple[int, tuple[int, int]]] = {}
        self._size = 0
        self._sym = None
        self._blocks: dict = {}

    def add(self, name: str, shape=(1, 1)) -> None:
        """Declare a block; ``shape`` is an int (column) or a (rows, cols) pair."""
        if self._sym is not None:
            raise RuntimeError(f"{self.name}: cannot add {name!r} after symbols() was called")
        if name in self._entries:
            raise ValueError(f"{self.name}: entry {name!r} declared twice")
        shape = (int(shape), 1) if np.isscalar(shape) else (int(shape[0]), int(shape[1]))
        self._entries[name] = (self._size, shape)
        self._size += shape[0] * shape[1]

    def __contains__(self, name) -> bool:
        return name in self._entries

    @property
    def size(self) -> int:
        return self._size

    @property
    def names(self) -> list[str]:
        return list(self._entries)

    def shape(self, name: str) -> tuple[int, int]:
        return self._entries[self._check(name)][1]

    def indices(self, name: str) -> np.ndarray:
        """Flat indices of a block, shaped like the block."""
        start, (r, c) = self._entries[self._check(name)]
        return np.arange(start, start + r * c).reshape((r, c), order="F")

    def symbols(self, sym_type=ca.SX) -> dict:
        """Make (once) the flat symbol and return its blocks by name."""
        if self._sym is None:
            self._sym = sym_type.sym(self.name, self._size)
            for name, (start, (r, c)) in self._entries.items():
                self._blocks[name] = ca.reshape(self._sym[start:start + r * c], r, c)
        return dict(self._blocks)

    @property
    def flat(self):
        """The flat symbol (after :meth:`symbols`)."""
        if self._sym is None:
            raise RuntimeError(f"{self.name}: call symbols() first")
        return self._sym

    def pack(self, values: dict, fill: float = 0.0) -> np.ndarray:
        """Flat numpy vector from a dict of blocks (scalars broadcast); others at ``fill``."""
        out = np.full(self._size, float(fill))
        for name, v in values.items():
            start, (r, c) = self._entries[self._check(name)]
            block = np.broadcast_to(np.asarray(v, dtype=float), (r, c)) if np.ndim(v) != 1 or r * c == 1 \
                else np.asarray(v, dtype=float).reshape((r, c), order="F")
            out[start:start + r * c] = np.asarray(block).ravel(order="F")
        return out

    def unpack(self, vec) -> dict:
        """Dict of numpy blocks from a flat vector (scalars as floats, columns as 1-D)."""
        vec = np.asarray(vec, dtype=float).ravel()
        if vec.size != self._size:
            raise ValueError(f"{self.name}: expected {self._size} values, got {vec.size}")
        out = {}
        for name, (start, (r, c)) in self._entries.items():
            block = vec[start:start + r * c]
            if r * c == 1:
                out[name] = float(block[0])
            elif c == 1:
                out[name] = block.copy()
            else:
                out[name] = block.reshape((r, c), order="F")
        return out

    def _check(self, name):
        if name not in self._entries:
            raise KeyError(f"{self.name} has no entry {name!r}; entries: {', '.join(self._entries)}")
        return name
