"""The paper's Figure 4 regions (Section III): the rule that names the four regions of a
stiffness map on measured quantities, and the region column of a sweep's CSV."""
from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ocp.parallel.grid import RESULT_COLUMNS
from ocp.parallel.store import SweepStore, key_of

REGIONS = (1, 2, 3, 4)




REGION_RULE = (
    "scores s_X = (X - min X) / (max X - min X) over the ok cases of the map, for X = L, PL and "
    "the deviation extent D = deviation_max - deviation_min; "
    "region 2 (almost no lift): s_L < 1/3; "
    "region 1 (lift with a large, non-planar deviation): s_L >= 1/3 and s_D >= 1/3; "
    "region 3 (best lift and power loading, near-planar: insect-like): s_L >= 1/2, s_PL >= 1/2, s_D < 1/3; "
    "region 4 (some lift, but low lift or power loading): every other ok case; "
    "a quantity constant over the map scores 1 (L, PL) or 0 (D); failed cases: no region")
"""The region rule of :func:`classify_regions`, as stored with the results."""


def classify_regions(rows: Sequence[dict]) -> list:
    """Region (1-4, or "" for a failed case) of each row of a map, by :data:`REGION_RULE`.

    The paper reads four regions off Figure 4 by eye (Section III): 1, small k_r and k_d,
    enough lift, erratic large deviation (R1); 2, almost no lift (R2); 3, the largest,
    best lift and power loading, insect-like (R3); 4, high k_d and low k_r, low lift and
    power loading (R4). This rule puts those words on measured quantities only (never
    on the stiffnesses, nor on the paper's absolute L = 1), each scored against the
    map's own range so that it holds whatever the model's overall lift level:

    ========  =================================================================
    region    rule (s_X = (X - min X) / (max X - min X) over the map's ok cases)
    ========  =================================================================
    2         s_L < 1/3                                   almost no lift
    1         s_L >= 1/3 and s_D >= 1/3                   lift, large deviation
    3         s_L >= 1/2 and s_PL >= 1/2 and s_D < 1/3    best L and PL, planar
    4         any other ok case                           low lift or PL
    ========  =================================================================

    with D = deviation_max_deg - deviation_min_deg the deviation extent. A quantity
    constant over the map marks no case as bad: L and PL score 1, D scores 0.

    Parameters
    ----------
    rows : sequence of dict
        Rows with L, PL, deviation_min_deg, deviation_max_deg and status.

    Returns
    -------
    list of int or ""
    """
    ok = [r["status"] == "ok" and all(math.isfinite(r[c]) for c in RESULT_COLUMNS) for r in rows]
    L = np.array([r["L"] for r in rows], dtype=float)
    PL = np.array([r["PL"] for r in rows], dtype=float)
    D = np.array([r["deviation_max_deg"] - r["deviation_min_deg"] for r in rows], dtype=float)
    mask = np.array(ok, dtype=bool)

    def score(v, if_constant):
        if not mask.any():
            return np.full_like(v, np.nan)
        lo, hi = v[mask].min(), v[mask].max()
        return np.full_like(v, if_constant) if hi == lo else (v - lo) / (hi - lo)

    # a quantity that does not vary over the map marks no case as bad (low L or PL, large D)
    sL, sPL, sD = score(L, 1.0), score(PL, 1.0), score(D, 0.0)
    out = []
    for i, good in enumerate(ok):
        if not good:
            out.append("")
        elif sL[i] < 1 / 3:
            out.append(2)
        elif sD[i] >= 1 / 3:
            out.append(1)
        elif sL[i] >= 1 / 2 and sPL[i] >= 1 / 2:
            out.append(3)
        else:
            out.append(4)
    return out


def region_shares(regions: Sequence) -> list[dict]:
    """Cases and share of the map of each region (failed cases as region "none").

    Returns rows ``{"region", "n_cases", "share"}``, shares summing to 1.
    """
    n = len(regions)
    labels = list(REGIONS) + ["none"]
    counts = {lab: 0 for lab in labels}
    for r in regions:
        counts[r if r in REGIONS else "none"] += 1
    return [{"region": lab, "n_cases": counts[lab], "share": counts[lab] / n if n else math.nan}
            for lab in labels]


def map_regions(path: Path | str, keys: Sequence[tuple]) -> list[dict]:
    """The map of ``keys`` stored at ``path`` (in ``keys`` order), each row with its region
    (:func:`classify_regions`); nothing is written (:func:`write_regions` stores the column)."""
    rows = [dict(r) for r in SweepStore(path).rows(keys)]
    for r, reg in zip(rows, classify_regions(rows)):
        r["region"] = reg
    return rows


def write_regions(path: Path | str, rows: Sequence[dict]) -> None:
    """Write the region column of ``rows`` (:func:`map_regions`) into the CSV at ``path``.

    Rows of other keys in the file keep theirs. The file is replaced atomically.
    """
    store = SweepStore(path)
    updated = {key_of(r): r for r in rows}
    store.rewrite([updated.get(k, r) for k, r in store.done.items()])


def finish_regions(path: Path | str, keys: Sequence[tuple]) -> list[dict]:
    """Classify the map of ``keys`` stored at ``path`` and write the region column
    (:func:`map_regions`, then :func:`write_regions`). Returns the map's rows (in ``keys``
    order) with their regions."""
    rows = map_regions(path, keys)
    write_regions(path, rows)
    return rows
