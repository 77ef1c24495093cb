"""studies.regions: the Figure 4 region rule and the region column of a sweep."""
import math

import pytest

from ocp.parallel.grid import COLUMNS
from ocp.parallel.sweep import run_sweep
from studies.regions import classify_regions, finish_regions, region_shares
from tests.ocp.parallel._cases import FAST, GRID, read_rows


def synthetic(L, PL, D, status="ok"):
    return {"k_r": 1.0, "k_d": 1.0, "k_s": 1.0, "C_in": 1.0, "L": L, "PL": PL, "stroke_amp_deg": 1.0,
            "rotation_amp_deg": 1.0, "deviation_min_deg": -D / 2, "deviation_max_deg": D / 2,
            "region": "", "status": status}


def test_region_rule_branches():
    # L, PL, D span [0, 1] exactly, so the scores are the values themselves
    rows = [synthetic(0.0, 1.0, 0.0),   # no lift -> 2, whatever its PL
            synthetic(1.0, 0.0, 1.0),   # lift, large deviation -> 1
            synthetic(0.9, 0.9, 0.1),   # best L and PL, planar -> 3
            synthetic(0.9, 0.2, 0.1),   # lift but low PL -> 4
            synthetic(0.4, 0.9, 0.1),   # some lift (between 1/3 and 1/2) -> 4
            synthetic(0.3, 0.9, 0.9),   # L below 1/3 beats a large deviation -> 2
            synthetic(math.nan, math.nan, math.nan, "failed: x")]
    assert classify_regions(rows) == [2, 1, 3, 4, 4, 2, ""]


def test_region_rule_is_scale_free():
    rows = [synthetic(L, PL, D) for L, PL, D in ((0.0, 1.0, 0.0), (1.0, 0.0, 1.0), (0.9, 0.9, 0.1), (0.9, 0.2, 0.1))]
    scaled = [dict(r, L=1e-3 * r["L"] + 0.05, PL=7 * r["PL"]) for r in rows]
    assert classify_regions(rows) == classify_regions(scaled)


def test_region_rule_constant_map_is_region_3():
    assert classify_regions([synthetic(0.1, 0.3, 1.0)] * 3) == [3, 3, 3]


def test_region_shares_sum_to_one():
    shares = region_shares([1, 3, 3, 4, "", 2, 3])
    assert sum(s["share"] for s in shares) == pytest.approx(1.0)
    assert {s["region"]: s["n_cases"] for s in shares} == {1: 1, 2: 1, 3: 3, 4: 1, "none": 1}


def test_finish_regions_writes_the_column_and_keeps_other_rows(tmp_path):
    path = tmp_path / "sweep.csv"
    other = [(20.0, 30.0, 33.92, 21.0)]
    run_sweep(other, path, FAST, workers=1, progress=False)
    run_sweep(GRID, path, FAST, workers=1, progress=False)
    rows = finish_regions(path, GRID.cases())
    assert len(rows) == len(GRID)
    stored = read_rows(path)
    assert len(stored) == len(GRID) + 1 and list(stored[0]) == list(COLUMNS)
    regions = {(float(r["k_r"]), float(r["k_d"])): r["region"] for r in stored}
    assert regions[(20.0, 30.0)] == ""  # not part of this map
    expected = classify_regions(rows)
    assert [regions[(r["k_r"], r["k_d"])] for r in rows] == [str(e) for e in expected]
