"""studies.reproduce: smoke run into a tmp dir (files, the paper beside ours), CLI errors, map input."""
import subprocess
import sys

import pandas as pd
import pytest

from studies import claims, paper
from studies.reproduce import figure4_map, make_plan, main


def test_figure4_map_reads_an_explicit_csv_only_at_the_paper_point(tmp_path):
    path = tmp_path / "sweep.csv"
    pd.DataFrame([dict(k_r=2.0, k_d=30.0, k_s=33.92, C_in=21.0, L=0.1, PL=0.3, status="ok"),
                  dict(k_r=2.0, k_d=30.0, k_s=40.0, C_in=21.0, L=0.2, PL=0.3, status="ok")]).to_csv(path, index=False)
    rows, source = figure4_map(make_plan("smoke", 0.08), tmp_path, path, 1)
    assert len(rows) == 1 and rows[0]["L"] == 0.1 and "not recomputed" in source


def test_cli_errors_are_one_line(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "studies.reproduce", "--out", str(tmp_path),
                           "--sweep-csv", str(tmp_path / "missing.csv")], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "--sweep-csv" in proc.stderr


@pytest.mark.slow
def test_smoke_run_writes_the_report_with_the_paper_beside_ours(tmp_path, capsys):
    assert main(["--smoke", "--out", str(tmp_path)]) == 0
    for name in ("reproduction.md", "beside.csv", "table_ii.csv", "kinematics.csv", "figure4_regions.csv",
                 "claims.csv", "sensitivity.csv", "survival.csv", "scale_fit.csv", "scale_table_ii.csv", "run.json",
                 "sweep.csv"):
        assert (tmp_path / name).is_file(), name
    md = (tmp_path / "reproduction.md").read_text()
    assert "SMOKE RUN" in md and "DIAGNOSIS" in md
    t2 = pd.read_csv(tmp_path / "table_ii.csv").set_index("case")
    ref = paper.table_ii()
    for case in ref.index:
        assert t2.loc[case, "L_paper"] == ref.loc[case, "L"]
        assert f"| {case} | {ref.loc[case, 'L']:.4g} | {t2.loc[case, 'L']:.4g} |" in md
    bes = pd.read_csv(tmp_path / "beside.csv")
    assert (bes["difference"] - (bes["ours"] - bes["paper"])).abs().max() < 1e-12
    assert {"L R3", "PL R3"} <= set(bes["quantity"])
    kin = pd.read_csv(tmp_path / "kinematics.csv")
    assert 72.2 in set(kin["paper"]) and 64.0 in set(kin["paper"]) and 7.9 in set(kin["paper"])
    sens = pd.read_csv(tmp_path / "sensitivity.csv")
    from ocp.reproduction import one_at_a_time
    assert list(sens["choice"]) == [c.label for c in one_at_a_time()]
    default = sens.set_index("choice").loc["default"]
    assert default["L_R3"] == pytest.approx(t2.loc["R3", "L"], rel=1e-9)  # same model, same options
    wings = sens.set_index("choice").loc["lift_wings=1"]
    assert wings["L_R3"] == pytest.approx(default["L_R3"] / 2, rel=1e-9)  # one wing carries half
    cl = pd.read_csv(tmp_path / "claims.csv")
    assert len(cl) == len(claims.CLAIMS) and set(cl["verdict"]) <= set(claims.VERDICTS)
    fit = pd.read_csv(tmp_path / "scale_fit.csv")
    assert list(fit["variant"]) == ["C_in", "inertia", "aero"]
