"""studies.paper: the paper's optimization set-up, read once from its tables and passed to ocp.optimize
(which holds no paper number)."""
import pytest

from ocp.optimize.options import StiffnessOptions
from studies import paper


def test_table_iii_bounds_are_the_csv_rows_of_the_three_stiffnesses():
    assert paper.table_iii_bounds() == {"k_s": (20.0, 200.0), "k_r": (2.0, 50.0), "k_d": (30.0, 7000.0)}
    b = paper.table_iii_bounds()
    b["k_s"] = (0.0, 1.0)
    assert paper.table_iii_bounds()["k_s"] == (20.0, 200.0)  # a new dict each call: no shared state


def test_r3_is_table_ii_and_the_first_start_of_the_studies():
    assert paper.r3_stiffness() == {"k_s": 33.92, "k_r": 8.0, "k_d": 1410.0}
    o = paper.r3_start(StiffnessOptions())
    assert (o.first_start, o.first_start_name) == (paper.r3_stiffness(), "R3")
    assert StiffnessOptions().first_start is None  # the library's own default is the middle of the bounds


def test_case_names_are_table_iv_columns_for_its_c_in_only():
    assert paper.case_names("A", paper.TABLE_IV_C_IN) == ["A1", "A2", "A3", "A4", "A5", "A6"]
    assert paper.case_name("B", 21.0) == "B3" and paper.case_name("B", 21.0 + 1e-12) == "B3"
    assert paper.case_name("B", 40.0) == "B@C_in=40" == paper.stiffness_problem("B", 40.0).default_case


def test_a_paper_problem_has_table_iii_and_category_a_its_fixed_k_d():
    a = paper.stiffness_problem("A", 21.0, min_lift=0.5)
    assert (a.bounds, a.k_d_fixed, a.min_lift) == (paper.table_iii_bounds(), 50000.0, 0.5)
    assert a.full_params({"k_s": 30.0, "k_r": 4.0})["k_d"] == paper.K_D_CATEGORY_A
    b = paper.stiffness_problem("B", 21.0)
    assert b.free == ("k_s", "k_r", "k_d") and b.k_d_fixed is None
    # the geometric middle, the library's default first start, is not R3
    assert b.middle() == pytest.approx({"k_s": 200.0 ** 0.5 * 20.0 ** 0.5, "k_r": 10.0, "k_d": (30 * 7000) ** 0.5})


def test_figure4_grid_holds_table_ii_cases_but_r4():
    grid = paper.figure4_grid()
    assert len(grid) == 1000 and grid.shape == (10, 100, 1, 1)
    cases = set(grid.cases())
    for case in ("R1", "R2", "R3"):
        r = paper.table_ii().loc[case]
        assert (float(r["k_r"]), float(r["k_d"]), float(r["k_s"]), float(r["C_in"])) in cases
    assert (4.0, 1800.0, 33.92, 21.0) not in cases  # the paper's R4 is between two grid columns
    assert paper.r3_coefficients() == {"k_s": 33.92, "k_r": 8.0, "k_d": 1410.0, "C_in": 21.0}
