"""The paper's published numbers, shipped as package data (see data/SOURCE.md)."""
from __future__ import annotations

from importlib import resources

import pandas as pd

SOURCE = "000_ff3e69ed7fd9cf3c (the paper's text), Tables I-IV"
R3_KINEMATICS = {"stroke_amp_deg": 72.2, "rotation_amp_deg": 64.0, "deviation_max_deg": 7.9}
"""Section III, case R3: stroke and rotation amplitudes and maximum deviation [deg]."""
R1_KINEMATICS = {"rotation_amp_deg_above": 120.0, "deviation_min_deg": 17.3, "deviation_max_deg": 49.0}
"""Section III, case R1: rotation beyond 120 deg, deviation between 17.3 and 49 deg."""
MEAN_PL = {"A": 0.3306, "B": 0.3541}
"""Section IV: mean optimal power loading of categories A and B [s/m]."""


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
