"""The paper's published numbers, shipped as package data (see data/SOURCE.md)."""
from __future__ import annotations

from importlib import resources

import pandas as pd

from dynamics.equations import PARAM_NAMES

SOURCE = "000_ff3e69ed7fd9cf3c (the paper's text), Tables I-IV"
R3_KINEMATICS = {"stroke_amp_deg": 72.2, "rotation_amp_deg": 64.0, "deviation_max_deg": 7.9}
"""Section III, case R3: stroke and rotation amplitudes and maximum deviation [deg]."""
R1_KINEMATICS = {"rotation_amp_deg_above": 120.0, "deviation_min_deg": 17.3, "deviation_max_deg": 49.0}
"""Section III, case R1: rotation beyond 120 deg, deviation between 17.3 and 49 deg."""
MEAN_PL = {"A": 0.3306, "B": 0.3541}
"""Section IV: mean optimal power loading of categories A and B [s/m]."""
FIGURE4_K_R = (2.0, 20.0, 2.0)
"""Section III's map (Figure 4): k_r from, to, step [-]."""
FIGURE4_K_D = (30.0, 2010.0, 20.0)
"""Section III's map (Figure 4): k_d from, to, step [-]."""
FIGURE4_C_IN = 21.0
"""Section III's map (Figure 4) and Table II: C_in [-]."""


def table(name: str) -> pd.DataFrame:
    """One of ``table_i_morphology``, ``table_ii_cases``, ``table_iii_bounds``, ``table_iv_fourier``."""
    path = resources.files("studies") / "data" / f"{name}.csv"
    if not path.is_file():
        raise ValueError(f"no paper table {name!r}; known: table_i_morphology, table_ii_cases, "
                         "table_iii_bounds, table_iv_fourier")
    with path.open() as fh:
        return pd.read_csv(fh)


def table_ii() -> pd.DataFrame:
    """Table II indexed by case: C_in, k_s, k_r, k_d, PL [s/m], L."""
    df = table("table_ii_cases").set_index("case")
    return df.rename(columns={"PL_mean_s_per_m": "PL"})


# Further numbers quoted in the text (000_ff3e69ed7fd9cf3c, Sections III and IV; see data/paper_claims.md)
RESONANT_K_S = 33.92
"""Section III: the resonant stroke stiffness (2 pi)^2 I_zz / I_xx [-]."""
FIGURE4_K_S = RESONANT_K_S
"""Section III's map (Figure 4) and Table II: k_s [-], the resonant value."""
C_IN_L1_SECTION_III = 17.0
"""Section III: C_in above about 17 gives L >= 1 [-]."""
C_IN_L1_B = 16.8
"""Section IV: C_in >= 16.8 gives L >= 1 in category B [-]."""
A_PHI1_DEG = 55.0
"""Section IV: first-harmonic stroke amplitude of the optima, about 55 deg in both categories."""
B_DEVIATION_DEG = 6.0
"""Section IV: deviation of category B's figure-of-eight, about 6 deg."""
SYMMETRIC_DEG = 0.03
"""Section IV: |phi_0|, |psi_0| < 0.03 deg (symmetric motions)."""


# The optimization set-up of Section IV, as the studies pass it to ocp.optimize (which has no paper defaults)
TABLE_IV_C_IN = (17.0, 19.0, 21.0, 23.0, 25.0, 27.0)
"""Table IV: the input-torque coefficients of columns 1..6 (A1..A6, B1..B6) [-]."""
K_D_CATEGORY_A = 50000.0
"""Section IV: the deviation stiffness that suppresses deviation in category A [-] (outside Table III)."""
STIFFNESS_NAMES = PARAM_NAMES[:3]
"""The spring stiffness coefficients k_s, k_r, k_d (the model's parameters but C_in)."""


def table_iii_bounds() -> dict:
    """Table III's (min, max) of k_s, k_r, k_d [-] (``data/table_iii_bounds.csv``), a new dict each call."""
    df = table("table_iii_bounds").set_index("symbol")
    return {n: (float(df.loc[n, "min"]), float(df.loc[n, "max"])) for n in STIFFNESS_NAMES}


def r3_stiffness() -> dict:
    """k_s, k_r, k_d of Table II's case R3 (Section III's insect-like wingbeat) [-]: the optimizers' first start."""
    return {n: v for n, v in r3_coefficients().items() if n in STIFFNESS_NAMES}


def figure4_grid(k_r=FIGURE4_K_R, k_d=FIGURE4_K_D):
    """The ``ocp.parallel.grid.SweepGrid`` of Section III's map: ``k_r`` and ``k_d`` as (from, to,
    step) (default the paper's 10 x 100 cases), k_s = 33.92, C_in = 21."""
    from ocp.parallel.grid import SweepGrid, axis_values
    return SweepGrid(axis_values(*k_r, name="k_r"), axis_values(*k_d, name="k_d"), (FIGURE4_K_S,), (FIGURE4_C_IN,))


def r3_coefficients() -> dict:
    """k_s, k_r, k_d and C_in of Table II's case R3 [-], a new dict each call."""
    r3 = table_ii().loc["R3"]
    return {n: float(r3[n]) for n in PARAM_NAMES}


def case_name(category: str, C_in: float) -> str:
    """Table IV's column name, ``A1``..``B6``, for one of its C_in; else ocp's default
    (``StiffnessProblem.default_case``), e.g. ``B@C_in=40``. ``category`` is ``"A"`` or ``"B"``
    and ``C_in`` a finite number > 0 (ValueError otherwise)."""
    for i, c in enumerate(TABLE_IV_C_IN, start=1):
        if abs(float(C_in) - c) <= 1e-9 * c:
            return f"{category}{i}"
    return stiffness_problem(category, C_in).default_case


def case_names(category: str, c_ins) -> list[str]:
    """:func:`case_name` of each C_in, in order (``optimize_category(..., cases=)``)."""
    return [case_name(category, c) for c in c_ins]


def problem_args(category: str) -> dict:
    """The paper's bounds and fixed k_d of a category, as keyword arguments of ``StiffnessProblem`` and
    ``StiffnessOptimizer``: Table III's bounds; in category A, k_d = K_D_CATEGORY_A (Section IV)."""
    return dict(bounds=table_iii_bounds(), k_d_fixed=K_D_CATEGORY_A if category == "A" else None)


def stiffness_problem(category: str, C_in: float, min_lift: float = 1.0):
    """The ``ocp.optimize.problem.StiffnessProblem`` of Section IV at ``C_in`` (:func:`problem_args`)."""
    from ocp.optimize.problem import StiffnessProblem
    return StiffnessProblem(category, float(C_in), min_lift=float(min_lift), **problem_args(category))


def r3_start(options):
    """``options`` (a ``StiffnessOptions`` or ``CMAESOptions``) starting from R3 (:func:`r3_stiffness`)."""
    from dataclasses import replace
    return replace(options, first_start=r3_stiffness(), first_start_name="R3")
