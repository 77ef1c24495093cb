"""Smoke tests of ``python -m studies.cases``: files, columns, numbers, failures, CLI errors."""
import json
import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from dynamics import Conventions, build_model
from ocp import Simulator
from studies import cases, paper
from tests.studies._figures import PNG_MAGIC, figure_texts

REQUIRED = ["case", "C_in", "k_s", "k_r", "k_d", "L", "PL", "L_paper", "PL_paper", "stroke_amp_deg",
            "rotation_amp_deg", "deviation_min_deg", "deviation_max_deg", "status"]


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("cases")
    assert cases.main(["--out", str(out), "--quick"]) == 0
    return out


@pytest.fixture(scope="module")
def table(quick_run):
    return pd.read_csv(quick_run / "table_ii.csv")


def test_table_columns_statuses_and_paper_values(table):
    assert list(table.columns[:len(REQUIRED)]) == REQUIRED
    assert list(table["case"]) == ["R1", "R2", "R3", "R4"]
    # under the default reading R1 spins past the stroke range in the quick run: a failed row
    # that says so, never "ok" with meaningless numbers (ocp.simulate.shooting.MOTION_RANGE)
    ok = table["status"] == "ok"
    assert ok[table["case"] == "R3"].all()
    assert table.loc[~ok, "status"].str.startswith("failed: left the model's range").all()
    assert np.isfinite(table.loc[ok, ["L", "PL", "stroke_amp_deg", "rotation_amp_deg"]].to_numpy()).all()
    assert table.loc[~ok, "L"].isna().all()
    ref = paper.table_ii()
    by_case = table.set_index("case")
    for col in ("C_in", "k_s", "k_r", "k_d", "L"):
        np.testing.assert_array_equal(by_case[col if col != "L" else "L_paper"], ref.loc[by_case.index, col])
    np.testing.assert_array_equal(by_case["PL_paper"], ref.loc[by_case.index, "PL"])
    np.testing.assert_allclose(by_case["L_diff"], by_case["L"] - by_case["L_paper"])
    np.testing.assert_allclose(by_case["PL_ratio"], by_case["PL"] / by_case["PL_paper"])
    assert np.isfinite(by_case.loc[ok.to_numpy(), "power_balance"]).all()


def test_table_numbers_are_the_simulators(table):
    # the study must only report the library's numbers: rerun R3 directly
    res = Simulator(options=cases.shooting_options(quick=True)).run(33.92, 8, 1410, 21)
    r3 = table.set_index("case").loc["R3"]
    assert r3["L"] == pytest.approx(res.L, rel=1e-12)
    assert r3["PL"] == pytest.approx(res.PL, rel=1e-12)
    assert r3["stroke_amp_deg"] == pytest.approx(math.degrees(res.stroke_amp), rel=1e-12)
    assert r3["deviation_max_deg"] == pytest.approx(math.degrees(res.deviation_max), rel=1e-12)
    balance = (res.mean_power + res.mean_aero_power) / res.mean_power
    assert r3["power_balance"] == pytest.approx(balance, rel=1e-12)


def test_kinematics_beside_the_papers(quick_run, table):
    kin = pd.read_csv(quick_run / "kinematics_vs_paper.csv")
    assert list(kin.columns) == cases.KINEMATICS_COLUMNS
    r3 = kin[kin["case"] == "R3"].set_index("quantity")
    for quantity, value in paper.R3_KINEMATICS.items():
        assert r3.loc[quantity, "paper"] == value
        assert r3.loc[quantity, "ours"] == pytest.approx(table.set_index("case").loc["R3", quantity])
    np.testing.assert_allclose(kin["difference"], kin["ours"] - kin["paper"])
    r1 = kin[kin["case"] == "R1"].set_index("quantity")
    assert r1.loc["rotation_amp_deg", "paper"] == paper.R1_KINEMATICS["rotation_amp_deg_above"]
    ours = r1.loc["rotation_amp_deg", "ours"]
    if np.isfinite(ours):
        assert r1.loc["rotation_amp_deg", "claim_holds"] == ("yes" if ours > 120 else "no")
    else:  # R1 left the model's range (default reading, quick run): no verdict
        assert pd.isna(r1.loc["rotation_amp_deg", "claim_holds"])


def test_figures_and_run_record(quick_run):
    for name in cases.FIGURES:
        path = quick_run / name
        assert path.read_bytes()[:8] == PNG_MAGIC, name
        assert path.stat().st_size > 10_000, name
    record = json.loads((quick_run / "run.json").read_text())
    assert record["study"] == "cases"
    assert record["conventions"] == json.loads(json.dumps(Conventions().as_dict()))
    assert record["reading"] == "paper-implied"
    assert record["solver_options"]["n_wingbeats"] == 6
    assert record["solver_options"]["n_average"] == 2
    assert record["solver_options"]["integrator"] == "cvodes"
    assert set(record["cases"]) == {"R1", "R2", "R3", "R4"}
    assert record["wall_time_s"] > 0


def test_failing_case_is_reported_and_the_rest_continue(tmp_path, table):
    bad = paper.table_ii().loc[["R2", "R3"]].copy()
    bad.loc["R2", "k_r"] = -1.0
    result = cases.run_study(tmp_path, cases.shooting_options(quick=True, integrator="idas"), cases=bad)
    by_case = result.set_index("case")
    assert by_case.loc["R2", "status"].startswith("failed") and "k_r" in by_case.loc["R2", "status"]
    assert math.isnan(by_case.loc["R2", "L"])
    assert by_case.loc["R3", "status"] == "ok"
    # IDAS integrates the same model: R3 agrees with the CVODES run of the quick study
    assert by_case.loc["R3", "L"] == pytest.approx(table.set_index("case").loc["R3", "L"], rel=1e-4)
    written = pd.read_csv(tmp_path / "table_ii.csv")
    assert list(written["status"].str.startswith("failed")) == [True, False]
    for name in cases.FIGURES:
        assert (tmp_path / name).is_file()
    assert json.loads((tmp_path / "run.json").read_text())["solver_options"]["integrator"] == "idas"


def test_a_chosen_model_is_the_runs_and_is_recorded(tmp_path, table):
    # these three --set are the literal reading: tau_0 2 pi smaller, the paper's thin-airfoil
    # rotational coefficient, the sine basis
    assert cases.main(["--out", str(tmp_path), "--quick", "--set", "drive_reference=f_squared",
                       "--set", "rotational_coefficient=thin_airfoil", "--set", "fourier_basis=sin"]) == 0
    ours = pd.read_csv(tmp_path / "table_ii.csv").set_index("case")
    default = table.set_index("case")
    assert (ours["status"] == "ok").all()
    both = default["L"].notna()  # default R1 leaves the model's range in the quick run
    assert both["R3"] and ((ours["L"] - default["L"]).abs() > 1e-3 * default["L"].abs())[both].all()
    literal = Conventions.reading("literal")
    res = Simulator(build_model(literal), cases.shooting_options(quick=True)).run(33.92, 8, 1410, 21)
    assert ours.loc["R3", "L"] == pytest.approx(res.L, rel=1e-12)
    assert ours.loc["R3", "PL"] == pytest.approx(res.PL, rel=1e-12)
    record = json.loads((tmp_path / "run.json").read_text())
    assert record["reading"] == "literal"
    assert record["conventions"] == json.loads(json.dumps(literal.as_dict()))


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "studies.cases", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=120)


@pytest.mark.parametrize("args", [("--bogus",), ("--integrator", "nope"), ("--out",)])
def test_cli_bad_arguments_exit_2_with_one_line(args):
    proc = _cli(*args)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "error" in lines[0] and "Traceback" not in proc.stderr


def test_cli_out_pointing_at_a_file_exits_2(tmp_path):
    target = tmp_path / "not_a_folder.txt"
    target.write_text("x")
    proc = _cli("--out", str(target), "--quick")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "--out" in lines[0] and "Traceback" not in proc.stderr
    assert target.read_text() == "x"


# --- figures and console with a failed case --------------------------------------------------

@pytest.fixture(scope="module")
def r1_r3_runs():
    """R1 (fails in the quick run under the default reading: it leaves the model's range) and R3."""
    options = cases.shooting_options(quick=True)
    simulator = Simulator(options=options)
    runs = cases.run_cases(simulator, paper.table_ii().loc[["R1", "R3"]])
    assert [r.success for r in runs] == [False, True]
    assert runs[0].status.startswith("failed: left the model's range")
    return simulator, options, runs


REASON = "left the model's range"


def test_chord_figure_names_its_rows_and_shows_a_failure_once(tmp_path, r1_r3_runs):
    simulator, options, runs = r1_r3_runs
    model = simulator.model
    fig = cases.figure_chords(runs, model, options, tmp_path / "f6.png", model.morphology.r2_hat)
    assert (tmp_path / "f6.png").read_bytes()[:8] == PNG_MAGIC
    texts = figure_texts(fig)
    # the failure: said once, in one panel spanning R1's column, titled with the case
    assert sum(REASON in t for t in texts) == 1
    failed = [ax for ax in fig.axes if any(REASON in t.get_text() for t in ax.texts)]
    assert len(failed) == 1 and failed[0].get_title() == "R1: failed"
    spec = failed[0].get_subplotspec()
    assert (spec.rowspan, spec.colspan) == (range(0, 3), range(0, 1))
    assert not any(t == "R1" for t in texts)  # no second, stray column title
    # the rows are named on the first column that draws a case (R3's), which is visible
    drawn = [ax for ax in fig.axes if ax.lines]
    assert len(drawn) == 3 and all(ax.axison for ax in drawn)
    assert [ax.get_ylabel() for ax in sorted(drawn, key=lambda a: -a.get_position().y0)] == [
        "full wingbeat\nvertical Z [mm]", "downstroke\nvertical Z [mm]", "upstroke\nvertical Z [mm]"]
    assert drawn[0].get_title() == "R3"


def test_other_figures_name_the_failure_not_nan(tmp_path, r1_r3_runs):
    simulator, options, runs = r1_r3_runs
    table = cases.table_ii(runs, paper.table_ii())
    figs = {"angles": cases.figure_angles(runs, options, tmp_path / "a.png"),
            "tips": cases.figure_tip_paths(runs, simulator.model, options, tmp_path / "t.png"),
            "lift": cases.figure_lift(runs, simulator, table, options, tmp_path / "l.png")}
    for name, fig in figs.items():
        texts = figure_texts(fig)
        assert not any("nan" in t.lower() for t in texts), name
        assert sum(REASON in t for t in texts) == 1, name
    assert f"R1 failed (not drawn): {REASON}" in figs["angles"]._suptitle.get_text()
    for name in ("tips", "lift"):
        r1, r3 = figs[name].axes[:2]
        assert r1.get_title().startswith("R1: failed") and not r1.axison
        # the y label and its numbers move to the first panel that draws a case
        assert r3.get_ylabel() and any(t.get_visible() and t.get_text() for t in r3.get_yticklabels())
    assert figs["lift"].axes[0].get_title() == "R1: failed (paper L = 1.35)"


def test_console_tables_show_a_failed_case_without_nan(capsys, table):
    kin = cases.kinematics_vs_paper(table)
    cases._print_tables(table, kin)
    out = capsys.readouterr().out
    assert "nan" not in out.lower()
    lines = out.splitlines()
    header = lines[1].split()
    assert header == list(cases.COLUMNS)  # the columns kept
    r1 = next(line for line in lines if line.split()[:1] == ["R1"])
    assert "failed: left the model's range" in r1
    cells = r1.split()
    assert cells[header.index("L")] == "-" and cells[header.index("PL")] == "-"
    r1_kin = [line.split() for line in lines if line.split()[:1] == ["R1"]][1:]
    assert len(r1_kin) == 3 and all(c[3] == "-" and c[5] == "-" for c in r1_kin)
    # the CSV keeps NaN: it is data
    assert math.isnan(float(table.set_index("case").loc["R1", "L"]))
