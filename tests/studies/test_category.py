"""Smoke tests of ``python -m studies.category_a`` / ``category_b`` (--quick): files and numbers."""
import json
import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from dynamics import Conventions, build_model
from ocp.optimize.problem import OPTIMA_COLUMNS
from ocp.simulate.shooting import Simulator
from ocp.fourier import TABLE_IV_ROWS, fourier_table
from studies import category, category_a, category_b, paper
from tests.studies._figures import PNG_MAGIC

FILES = ("optima.csv", "table_iv.csv", "table_iv_paper_vs_ours.md", "kinematics.csv", "summary.json", "run.json",
         *category.FIGURES)
LITERAL = Conventions.reading("literal")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    # The literal reading: these tests pin what it gives (A3 infeasible at L >= 1 with a C_in
    # threshold above 21, B2 and B3 feasible at min_lift 0.05); the paper-implied reading
    # lifts 2 pi more strongly and gives other optima.
    root = tmp_path_factory.mktemp("results")
    a, b = root / "category_a", root / "category_b"
    assert category_a.main(["--out", str(a), "--quick", "--c-in", "21", "--reading", "literal"]) == 0
    # B after A: its Figure 8/9 and summary pick up the sibling category_a folder
    assert category_b.main(["--out", str(b), "--quick", "--c-in", "19", "21", "--min-lift", "0.05",
                            "--no-threshold", "--reading", "literal"]) == 0
    return a, b


@pytest.mark.slow
def test_files_written(runs):
    for folder in runs:
        for name in FILES:
            assert (folder / name).is_file(), name
        for fig in category.FIGURES:
            assert (folder / fig).read_bytes()[:8] == PNG_MAGIC


@pytest.mark.slow
def test_paper_lift_infeasible_row_and_threshold(runs):
    a, _ = runs
    df = pd.read_csv(a / "optima.csv")
    assert list(df.columns[:len(OPTIMA_COLUMNS)]) == list(OPTIMA_COLUMNS)
    row = df.iloc[0]
    assert row["case"] == "A3" and row["C_in"] == 21.0
    assert row["status"].startswith("infeasible: max L = ") and row["L"] < 1
    assert row["L"] == pytest.approx(row["max_L"])
    s = json.loads((a / "summary.json").read_text())
    thr = s["thresholds"]["A"]
    assert thr["status"] == "ok" and thr["C_in"] > 21.0
    assert s["categories"]["A"]["n_feasible"] == 0


@pytest.mark.slow
def test_feasible_rows_are_the_librarys_numbers(runs):
    _, b = runs
    df = pd.read_csv(b / "optima.csv")
    assert list(df["case"]) == ["B2", "B3"]
    assert (df["status"] == "ok").all()
    assert (df["L"] >= 0.05 - 1e-6).all()
    # category B has a soft-deviation basin (k_d at its bound) where L = min_lift is not active
    np.testing.assert_array_equal(df["lift_active"], df["L"] - 0.05 <= 1e-5)
    np.testing.assert_allclose(df["L_diff"], df["L_transient"] - df["L"])
    # quick: 10 x 3 mesh and a 10-wingbeat transient, so agreement to ~1 % only (fine mesh: test_stiffness)
    np.testing.assert_allclose(df["PL_transient"], df["PL"], rtol=2e-2)
    # the transient column is the Simulator's of the run's (literal) model, rerun at the row's stiffnesses
    options = category.stiffness_options(True).verification.transient
    r = df.iloc[1]
    tr = Simulator(build_model(LITERAL), options).run(r["k_s"], r["k_r"], r["k_d"], r["C_in"])
    assert tr.L == pytest.approx(r["L_transient"], rel=1e-9)
    assert tr.PL == pytest.approx(r["PL_transient"], rel=1e-9)
    default = Simulator(options=options).run(r["k_s"], r["k_r"], r["k_d"], r["C_in"])
    assert abs(default.L - tr.L) > 0.1 * abs(tr.L)


@pytest.mark.slow
def test_the_chosen_reading_is_recorded(runs):
    for folder in runs:
        record = json.loads((folder / "run.json").read_text())
        assert record["reading"] == "literal"
        assert record["conventions"] == json.loads(json.dumps(LITERAL.as_dict()))


@pytest.mark.slow
def test_the_other_category_of_another_model_is_left_out(runs, tmp_path, capsys):
    a, b = runs
    out = tmp_path / "category_b"
    # paper-pitch (the paper-implied drive with the paper's thin-airfoil rotational coefficient, the
    # default before 2026-12-21): the record category_b_paper_pitch holds that model's numbers
    assert category_b.main(["--out", str(out), "--quick", "--c-in", "21", "--min-lift", "0.05", "--no-threshold",
                            "--other", str(a), "--reading", "paper-pitch"]) == 0
    assert f"not using {a}" in capsys.readouterr().out
    s = json.loads((out / "summary.json").read_text())
    assert set(s["categories"]) == {"B"} and s["thresholds"] == {}
    assert json.loads((out / "run.json").read_text())["reading"] == "paper-pitch"
    # this model's B3 is not the literal one's (the quick paper-pitch run may even fail to optimize)
    ours = pd.read_csv(out / "optima.csv").set_index("case").loc["B3"]
    literal = pd.read_csv(b / "optima.csv").set_index("case").loc["B3"]
    assert literal["status"] == "ok"
    assert ours["status"] != "ok" or abs(ours["L_transient"] - literal["L_transient"]) > 0.1 * literal["L_transient"]
    from tests.studies._regression import check
    check(out, "category_b_paper_pitch")


@pytest.mark.slow
def test_side_by_side_workers_hold_the_given_model():
    from ocp.optimize.stiffness import StiffnessOptimizer
    options = category.stiffness_options(True, workers=2)
    optimizer = StiffnessOptimizer("B", build_model(LITERAL), options, **paper.problem_args("B"))
    try:
        assert optimizer.n_workers == 1
        p = dict(k_s=33.92, k_r=8.0, k_d=1410.0, C_in=21.0)
        # while a worker is free the first call goes to it, the second runs here
        from ocp.optimize.solvers import StartSolvers
        there, here = optimizer._side.run([(StartSolvers.run_transient, (p,)), (StartSolvers.run_transient, (p,))])
        assert not optimizer._side.broken
    finally:
        optimizer.close()
    expected = Simulator(build_model(LITERAL), options.verification.transient).run(**p)
    default = Simulator(options=options.verification.transient).run(**p)
    assert there.L == here.L == pytest.approx(expected.L, rel=1e-12)
    assert abs(default.L - expected.L) > 0.1 * abs(expected.L)


@pytest.mark.slow
def test_ga_nm_population_workers_run_the_given_model():
    pytest.importorskip("pymoo")
    from ocp.optimize.stiffness import StiffnessOptimizer

    def optimum(model, workers):
        optimizer = StiffnessOptimizer("B", model, category.stiffness_options(True), min_lift=0.05,
                                       **paper.problem_args("B"))
        try:
            (res,) = category.run_ga_nm(optimizer, (21.0,), True, lambda line: None, workers)
        finally:
            optimizer.close()
        assert not res.status.startswith("failed"), res.status
        return res

    pooled, here = optimum(build_model(LITERAL), 2), optimum(build_model(LITERAL), 1)
    default = optimum(build_model(), 1)
    for q in ("k_s", "k_r", "k_d", "PL", "L"):  # the population ran in 2 processes: the same run
        assert getattr(pooled, q) == getattr(here, q), q
    assert pooled.n_evaluations == here.n_evaluations
    assert abs(default.L - here.L) > 0.1 * abs(here.L)


@pytest.mark.slow
def test_table_iv_from_the_kinematics_and_beside_the_paper(runs):
    _, b = runs
    tab = pd.read_csv(b / "table_iv.csv", index_col="row")
    assert list(tab.index[:len(TABLE_IV_ROWS)]) == list(TABLE_IV_ROWS)
    assert list(tab.columns) == ["B2", "B3"]
    kin = pd.read_csv(b / "kinematics.csv")
    k = kin[kin["case"] == "B3"]
    ours = fourier_table(k["t"].to_numpy(), np.vstack([k["phi_rad"], k["theta_rad"], k["psi_rad"]]))
    # kinematics.csv is the NLP's grid, table_iv its own finer samples: agreement to the fit
    assert ours["A_phi1_deg"] == pytest.approx(tab.loc["A_phi1_deg", "B3"], rel=1e-3)
    assert ours["gamma_phi_deg"] == pytest.approx(tab.loc["gamma_phi_deg", "B3"], abs=0.1)
    md = (b / "table_iv_paper_vs_ours.md").read_text()
    ref = paper.table("table_iv_fourier").set_index("row")
    p = ref.loc["A_phi1_deg", "B3"]
    o = tab.loc["A_phi1_deg", "B3"]
    assert f"| A_phi1_deg | B3 | {p:.4g} | {o:.4g} | {o - p:.4g} |" in md


@pytest.mark.slow
def test_summary_has_both_categories(runs):
    _, b = runs
    s = json.loads((b / "summary.json").read_text())
    assert set(s["categories"]) == {"A", "B"}
    assert s["paper_mean_PL"] == paper.MEAN_PL
    cb = s["categories"]["B"]
    df = pd.read_csv(b / "optima.csv")
    assert cb["n_feasible"] == 2 and cb["lift_active"] == f"{int(df['lift_active'].sum())}/2"
    assert cb["mean_PL"] == pytest.approx(df["PL"].mean())
    assert s["change_A_to_B_percent"] is None  # A had no feasible optimum (strict JSON: null, not NaN)
    assert s["paper_change_A_to_B_percent"] == pytest.approx(100 * (0.3541 / 0.3306 - 1))
    assert "A" in s["thresholds"]  # read from the sibling folder


def test_linear_fit_known_line():
    f = category.linear_fit([17, 19, 21, 23], [3 + 2 * c for c in (17, 19, 21, 23)])
    assert f["slope"] == pytest.approx(2) and f["intercept"] == pytest.approx(3) and f["r2"] == pytest.approx(1)
    assert math.isnan(category.linear_fit([1, 2], [1, 2])["slope"])


@pytest.mark.parametrize("args, msg", [(["--c-in", "-3"], "--c-in"), (["--min-lift", "0"], "--min-lift"),
                                       (["--method", "nope"], "--method")])
def test_cli_errors_are_one_line(tmp_path, args, msg):
    proc = subprocess.run([sys.executable, "-m", "studies.category_a", "--out", str(tmp_path), *args],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert msg in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_deviation_held_is_a_prescription_in_the_spec_and_only_in_category_a(tmp_path):
    _, args = category.parse("A", ["--out", str(tmp_path / "held"), "--deviation", "held", "--quick"])
    assert args.spec.prescription is not None and args.spec.prescription.angles == ("theta",)
    assert args.spec.with_(prescription=None) == category.parse("A", ["--out", str(tmp_path / "spring"),
                                                                      "--quick"])[1].spec
    # the folder's record names the held model: a spring run's folder is another model's
    record = json.loads((tmp_path / "held" / "fingerprint.json").read_text())
    assert "prescription" in json.dumps(record)
    proc = subprocess.run([sys.executable, "-m", "studies.category_b", "--out", str(tmp_path / "b"), "--deviation",
                           "held"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "--deviation" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


@pytest.fixture(scope="module")
def both_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("both") / "category_a"
    # the literal reading: min_lift 0.08 is feasible for it (MIN_LIFT_EXTRA of studies.reproduce)
    assert category_a.main(["--out", str(out), "--quick", "--c-in", "21", "--method", "both",
                            "--min-lift", "0.08", "--no-threshold", "--reading", "literal"]) == 0
    return out


@pytest.mark.slow
def test_method_both_writes_the_comparison(both_run):
    from ocp.optimize import compare
    assert (both_run / "pl_vs_wall_time.png").read_bytes()[:8] == PNG_MAGIC
    m = pd.read_csv(both_run / "methods.csv")
    assert list(m.columns) == list(compare.METHODS_COLUMNS)
    assert sorted(m["method"]) == ["collocation", "ga-nm"] and (m["case"] == "A3").all()
    opt = pd.read_csv(both_run / "optima.csv").set_index("method")
    c, g = (m[m["method"] == k].iloc[0] for k in ("collocation", "ga-nm"))
    for r in (c, g):  # the methods' own numbers, as in optima.csv
        o = opt.loc[r["method"]]
        assert r["status"] == o["status"]
        for q in ("PL", "L", "k_s", "k_r"):
            assert r[q] == pytest.approx(o[q], rel=1e-12)
        assert r["wall_s"] == pytest.approx(o["solve_s"], rel=1e-12)
        assert r["wall_ratio"] == pytest.approx(g["wall_s"] / c["wall_s"])
        assert r["optimize_ratio"] == pytest.approx(g["wall_s"] / c["optimize_s"])
        assert r["PL_diff"] == pytest.approx(c["PL"] - g["PL"])
        assert r["L_diff"] == pytest.approx(c["L"] - g["L"])
    assert 0 < c["optimize_s"] and 0 < c["check_s"] and c["optimize_s"] + c["check_s"] <= c["wall_s"]
    assert g["optimize_s"] == g["wall_s"] and g["check_s"] == 0
    assert g["n_evaluations"] == opt.loc["ga-nm", "n_evaluations"] and g["evaluation_unit"] == "model evaluations"
    # collocation: Ipopt iterations over its starts (optima.csv counts the starts)
    assert c["n_solves"] == opt.loc["collocation", "n_evaluations"] and c["n_evaluations"] > c["n_solves"]
    run = json.loads((both_run / "run.json").read_text())
    assert run["comparison"].startswith("Collocation vs GA + Nelder-Mead on 1 C_in")


@pytest.mark.slow
def test_every_written_column_is_in_the_data_dictionary(runs, both_run):
    from tests.studies._columns import check_folder
    for folder in (*runs, both_run):
        check_folder(None, "category", folder)


@pytest.mark.slow
def test_numbers_are_those_recorded_before_the_refactor(runs, both_run):
    from tests.studies._regression import check
    a, b = runs
    check(a, "category_a_literal")
    check(b, "category_b_literal")
    check(both_run, "category_a_both_literal")


def test_an_orbit_off_periodicity_is_not_a_verified_optimum():
    # a row whose shooting refinement failed keeps the collocation orbit (residual 0.034): it is
    # reported, but not counted among the verified optima nor in their mean PL
    rows = [dict(case=f"B{i}", C_in=c, k_s=100.0, k_r=5.0, k_d=50.0, PL=pl, L=1.0, status="ok", stable=True,
                 method="collocation", max_floquet_modulus=0.5, residual_ok=res_ok, lift_active=True)
            for i, (c, pl, res_ok) in enumerate([(17, 0.5, True), (19, 0.6, False), (21, 0.4, None)], start=1)]
    s = category.summarize({"B": pd.DataFrame(rows)}, {}, 1.0)
    c = s["categories"]["B"]
    assert c["n_feasible"] == 2 and c["mean_PL"] == pytest.approx(0.45) and c["not_periodic"] == ["B2"]
    assert c["n_residual_ok"] == "1/3" and c["n_status_ok"] == 3
    assert "not periodic, so not counted: B2" in category.summary_text(s)
