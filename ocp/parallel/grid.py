"""The cases of a sweep: grids of ``(k_r, k_d, k_s, C_in)`` and the row each case makes."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

KEY_COLUMNS = ("k_r", "k_d", "k_s", "C_in")
RESULT_COLUMNS = ("L", "PL", "stroke_amp_deg", "rotation_amp_deg", "deviation_min_deg", "deviation_max_deg")
COLUMNS = KEY_COLUMNS + RESULT_COLUMNS + ("region", "status")
MAX_GRID_CASES = 200_000
"""Most cases a sweep's command line accepts (the product of its axes; the paper's map has
1000): a 40-wingbeat case takes seconds, so 200 000 of them are already days of one machine,
and a grid beyond that is taken for a typo in START STOP STEP (``check_grid_size``)."""


def axis_values(start, stop, step, name: str = "axis") -> tuple[float, ...]:
    """Values ``start, start + step, ..., <= stop`` (stop included when on the grid).

    Values are ``start + i * step`` rounded to 12 significant digits, so a grid given as
    ``2 20 2`` is exactly ``2.0, 4.0, ..., 20.0`` and keys rows reproducibly.

    Raises ValueError (naming ``name``) for a non-positive step, ``stop < start``,
    non-finite numbers or more than 10^7 values.
    """
    try:
        start, stop, step = float(start), float(stop), float(step)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: START STOP STEP must be numbers, got {start!r} {stop!r} {step!r}") from None
    if not all(math.isfinite(v) for v in (start, stop, step)):
        raise ValueError(f"{name}: START STOP STEP must be finite, got {start} {stop} {step}")
    if step <= 0:
        raise ValueError(f"{name}: STEP must be > 0, got {step:g}")
    if stop < start:
        raise ValueError(f"{name}: STOP ({stop:g}) must be >= START ({start:g})")
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    if n > 10 ** 7:
        raise ValueError(f"{name}: {n} values is too many (at most 10^7); use a larger STEP")
    return tuple(float(f"{start + i * step:.12g}") for i in range(n))


def check_grid_size(*axes, names: str = "the grid", limit: int = MAX_GRID_CASES) -> int:
    """The number of cases of the full-factorial grid of ``axes`` (value sequences), at most ``limit``.

    Each axis is bounded by :func:`axis_values`; their product is bounded here, since two
    axes within their bounds can still make more cases than can ever be computed.

    Raises
    ------
    ValueError
        Naming ``names``, the count, the bound and how to get under it.
    """
    n = math.prod(len(a) for a in axes)
    if n > limit:
        raise ValueError(f"{names}: {n} cases is more than {limit} (ocp.parallel.grid.MAX_GRID_CASES); use a "
                         "larger STEP or a smaller range, or run the map in parts (one --out each)")
    return n


@dataclass(frozen=True)
class SweepGrid:
    """A full-factorial grid of the four coefficients.

    Attributes
    ----------
    k_r, k_d, k_s, C_in : tuple of float
        Values of each coefficient [-]; a single value fixes it. All four are given: no
        coefficient has a neutral default (the paper's Figure 4 grid is
        ``studies.paper.figure4_grid()``).
    """

    k_r: tuple
    k_d: tuple
    k_s: tuple
    C_in: tuple

    def __post_init__(self):
        for name in KEY_COLUMNS:
            vals = tuple(float(v) for v in np.atleast_1d(getattr(self, name)))
            if not vals:
                raise ValueError(f"SweepGrid.{name} needs at least one value")
            for v in vals:
                if not math.isfinite(v) or v < 0:
                    raise ValueError(f"SweepGrid.{name} values must be finite and >= 0, got {v!r}")
            object.__setattr__(self, name, vals)

    @property
    def shape(self) -> tuple[int, int, int, int]:
        return tuple(len(getattr(self, n)) for n in KEY_COLUMNS)

    def __len__(self) -> int:
        return int(np.prod(self.shape))

    def cases(self) -> list[tuple[float, float, float, float]]:
        """Every case as a key ``(k_r, k_d, k_s, C_in)``, k_r slowest... C_in fastest."""
        return [(a, b, c, d) for a in self.k_r for b in self.k_d for c in self.k_s for d in self.C_in]
