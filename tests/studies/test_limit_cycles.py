"""Smoke test of studies.limit_cycles --quick: files, columns, and numbers that must agree."""
import json

import numpy as np
import pandas as pd
import pytest

from studies import limit_cycles, paper


def test_quick_run_writes_consistent_files(tmp_path, capsys):
    assert limit_cycles.main(["--out", str(tmp_path), "--quick"]) == 0
    df = pd.read_csv(tmp_path / "limit_cycles.csv")
    assert list(df.columns[:len(limit_cycles.COLUMNS)]) == list(limit_cycles.COLUMNS)
    assert list(df.case) == ["R1", "R2", "R3", "R4"]
    table = paper.table_ii()
    np.testing.assert_allclose(df.L_paper, table.L.values)
    np.testing.assert_allclose(df.L_minus_paper, df.L - df.L_paper)
    ok = df.status == "Solve_Succeeded"
    assert ok.any()
    # where the transient is said to land, its L and PL are the cycle's to 0.5 %
    landed = df[df.transient_lands.astype(bool)]
    assert (abs(landed.L_transient / landed.L - 1) < 5e-3).all()
    assert (abs(landed.PL_transient / landed.PL - 1) < 5e-3).all()
    # the stability verdict is the Floquet modulus
    s = df[ok]
    assert (s.stable.astype(bool) == (s.max_floquet_modulus < 1)).all()
    assert (s.periodicity_residual < 1e-2).all()
    assert (tmp_path / "limit_cycles.png").stat().st_size > 1000
    rec = json.loads((tmp_path / "run.json").read_text())
    assert rec["study"] == "limit_cycles" and rec["mesh"]["n_intervals"] == 20
    out = capsys.readouterr().out
    assert "R3:" in out and "transient" in out


def test_bad_argument_is_one_line_exit_2(capsys):
    with pytest.raises(SystemExit) as e:
        limit_cycles.main(["--bogus"])
    assert e.value.code == 2
