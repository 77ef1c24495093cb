"""Smoke test of studies.limit_cycles --quick: files, columns, and numbers that must agree."""
import contextlib
import io
import json

import numpy as np
import pandas as pd
import pytest

from dynamics import Conventions, build_model
from ocp.simulate.shooting import ShootingOptions, Simulator
from studies import limit_cycles, paper


@pytest.fixture(scope="module")
def literal_run(tmp_path_factory):
    # The literal reading: the quick 20 x 4 mesh resolves its cycles to a periodicity
    # residual < 1e-2 (measured 0.9e-3..1.5e-3), and single shooting then closes every one to
    # < 1e-6 (measured ~1e-8). The paper-implied drive is 2 pi stronger and its larger motions
    # leave collocation further off (quick mesh: R1 0.78, R2 0.14), so the bound is the literal's.
    out = tmp_path_factory.mktemp("limit_cycles_literal")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert limit_cycles.main(["--out", str(out), "--quick", "--reading", "literal"]) == 0
    return out, printed.getvalue()


def test_quick_run_writes_consistent_files(literal_run):
    tmp_path, printed = literal_run
    df = pd.read_csv(tmp_path / "limit_cycles.csv")
    assert list(df.columns[:len(limit_cycles.COLUMNS)]) == list(limit_cycles.COLUMNS)
    assert list(df.case) == ["R1", "R2", "R3", "R4"]
    table = paper.table_ii()
    np.testing.assert_allclose(df.L_paper, table.L.values)
    np.testing.assert_allclose(df.L_minus_paper, df.L - df.L_paper)
    ok = df.found.astype(bool)
    assert ok.any()
    # where the transient is said to land, its L and PL are the cycle's to 0.5 %
    landed = df[df.transient_lands.astype(bool)]
    assert (abs(landed.L_transient / landed.L - 1) < 5e-3).all()
    assert (abs(landed.PL_transient / landed.PL - 1) < 5e-3).all()
    # the stability verdict is the Floquet modulus
    s = df[ok]
    assert (s.stable.astype(bool) == (s.max_floquet_modulus < 1)).all()
    assert (s.collocation_residual < 1e-2).all()
    # every reported cycle is periodic to 1e-6: refined by single shooting where collocation was not
    assert (df.residual_ok.astype(bool) == (ok & (df.periodicity_residual <= 1e-6))).all()
    assert s.residual_ok.astype(bool).all()
    refined = df.refined.astype(bool)
    assert refined.any()
    assert df.mesh[refined].str.fullmatch(r"single_shooting 1 interval\(s\) \(CVODES rtol 1e-10\)").all()
    assert (df.mesh[~refined] == "radau 20x4 (omega_z+omega_z)").all()
    assert df.refine_note[refined].str.startswith("single shooting from the cycle").all()
    # shooting against collocation on the same orbit: L and PL within 1 %
    r = df[refined]
    assert (abs(r.L / r.L_collocation - 1) < 1e-2).all() and (abs(r.PL / r.PL_collocation - 1) < 1e-2).all()
    assert (tmp_path / "limit_cycles.png").stat().st_size > 1000
    rec = json.loads((tmp_path / "run.json").read_text())
    assert rec["study"] == "limit_cycles" and rec["mesh"]["n_intervals"] == 20
    assert rec["refine_tol"] == limit_cycles.REFINE_TOL == 1e-6
    assert "R3:" in printed and "transient" in printed


def test_the_chosen_reading_is_the_runs_and_is_recorded(literal_run):
    out, _ = literal_run
    df = pd.read_csv(out / "limit_cycles.csv").set_index("case")
    literal = Conventions.reading("literal")
    rec = json.loads((out / "run.json").read_text())
    assert rec["reading"] == "literal"
    assert rec["conventions"] == json.loads(json.dumps(literal.as_dict()))
    # the study's transient of R3 (40 wingbeats, the last averaged) is the literal model's, not the default's
    r3 = paper.table_ii().loc["R3"]
    options = ShootingOptions(n_wingbeats=40, n_average=1)
    params = (r3.k_s, r3.k_r, r3.k_d, r3.C_in)
    ours = Simulator(build_model(literal), options).run(*params)
    default = Simulator(build_model(), options).run(*params)
    assert df.loc["R3", "L_transient"] == pytest.approx(ours.L, rel=1e-9)
    assert df.loc["R3", "PL_transient"] == pytest.approx(ours.PL, rel=1e-9)
    assert abs(default.L - ours.L) > 0.1 * abs(ours.L)


def test_bad_argument_is_one_line_exit_2(capsys):
    with pytest.raises(SystemExit) as e:
        limit_cycles.main(["--bogus"])
    assert e.value.code == 2
