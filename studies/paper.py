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
