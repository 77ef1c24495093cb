"""The stiffness-optimization problem of Section IV, shared by every method that solves it.

Maximize mean power loading PL over the spring stiffnesses, subject to L >= 1, the Table III
bounds on the coefficients and the amplitude bounds (Conventions.amplitude_bound,
Conventions.amplitude_definition). Category A frees (k_s, k_r) with k_d = 50000 (no
deviation); category B frees (k_s, k_r, k_d). C_in is a parameter (17, 19, ..., 27).

The collocation optimizer (issue 4) and the GA + Nelder-Mead baseline (issue 5) both take a
:class:`StiffnessProblem` and return an :class:`OptimumResult`, so their rows line up.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

CATEGORIES = ("A", "B")
C_IN_DEFAULT = (17.0, 19.0, 21.0, 23.0, 25.0, 27.0)
"""The paper's input-torque coefficients, columns 1..6 of Table IV."""
K_D_CATEGORY_A = 50000.0
"""Deviation stiffness that suppresses deviation in category A (Section IV)."""
TABLE_III_BOUNDS = {"k_s": (20.0, 200.0), "k_r": (2.0, 50.0), "k_d": (30.0, 7000.0)}
"""Table III bounds on the stiffness coefficients [-]."""
OPTIMA_COLUMNS = ("case", "C_in", "k_s", "k_r", "k_d", "PL", "L", "stroke_amp_deg", "rotation_amp_deg",
                  "deviation_amp_deg", "stable", "PL_transient", "L_transient", "starts", "solve_s", "status")
"""Columns of ``optima.csv`` (issue 4), in order; results add ``method`` and more after them."""


@dataclass(frozen=True)
class StiffnessProblem:
    """One optimization: category, input torque and bounds.

    Attributes
    ----------
    category : {"A", "B"}
    C_in : float
        Input torque coefficient [-].
    bounds : dict
        (min, max) of each stiffness coefficient; Table III by default.
    min_lift : float
        Lower bound on the lift-to-weight ratio L [-] (paper: 1).
    k_d_fixed : float
        k_d of category A [-].
    """

    category: str
    C_in: float
    bounds: dict = field(default_factory=lambda: dict(TABLE_III_BOUNDS))
    min_lift: float = 1.0
    k_d_fixed: float = K_D_CATEGORY_A

    def __post_init__(self):
        if self.category not in CATEGORIES:
            raise ValueError(f"category must be 'A' or 'B', got {self.category!r}")
        if not (math.isfinite(self.C_in) and self.C_in > 0):
            raise ValueError(f"C_in must be a positive finite number, got {self.C_in!r}")
        for name in ("k_s", "k_r", "k_d"):
            lo, hi = self.bounds[name]
            if not (0 <= lo < hi):
                raise ValueError(f"bounds[{name!r}] must satisfy 0 <= min < max, got {(lo, hi)}")

    @property
    def free(self) -> tuple[str, ...]:
        """Names of the optimized stiffnesses."""
        return ("k_s", "k_r") if self.category == "A" else ("k_s", "k_r", "k_d")

    def case_name(self, index: int) -> str:
        """Table IV column name, e.g. ``A3`` for the third C_in."""
        return f"{self.category}{index}"

    @property
    def default_case(self) -> str:
        """A1..B6 when C_in is one of the paper's, else e.g. ``B@C_in=40``."""
        for i, c in enumerate(C_IN_DEFAULT, start=1):
            if math.isclose(self.C_in, c):
                return self.case_name(i)
        return f"{self.category}@C_in={self.C_in:g}"

    def full_params(self, values: dict) -> dict:
        """k_s, k_r, k_d, C_in from the free values (k_d fixed in category A)."""
        out = {"k_d": self.k_d_fixed, **{k: float(values[k]) for k in self.free}, "C_in": float(self.C_in)}
        return {k: out[k] for k in ("k_s", "k_r", "k_d", "C_in")}


@dataclass
class OptimumResult:
    """An optimum (or a failed attempt) of a :class:`StiffnessProblem`.

    ``status`` is "ok" only when the method converged to a point satisfying the constraints;
    anything else says what went wrong and the numbers must not be used as an optimum.
    Angles in degrees, PL in s/m.
    """

    case: str
    category: str
    C_in: float
    method: str
    status: str
    k_s: float = math.nan
    k_r: float = math.nan
    k_d: float = math.nan
    PL: float = math.nan
    L: float = math.nan
    stroke_amp_deg: float = math.nan
    rotation_amp_deg: float = math.nan
    deviation_amp_deg: float = math.nan
    stable: bool | None = None
    max_floquet_modulus: float = math.nan
    PL_transient: float = math.nan
    L_transient: float = math.nan
    starts: str = ""
    solve_s: float = math.nan
    n_evaluations: int = 0
    message: str = ""
    history: list = field(default_factory=list, repr=False)
    extra: dict = field(default_factory=dict, repr=False)

    @property
    def success(self) -> bool:
        return self.status == "ok"

    def row(self) -> dict:
        """The ``optima.csv`` row: OPTIMA_COLUMNS first, then method, evaluations, message."""
        d = asdict(self)
        row = {k: d[k] for k in OPTIMA_COLUMNS}
        row.update(method=self.method, max_floquet_modulus=self.max_floquet_modulus,
                   n_evaluations=self.n_evaluations, message=self.message)
        return row
