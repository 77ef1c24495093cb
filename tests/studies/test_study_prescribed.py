"""python -m studies.prescribed: a Table IV column prescribed, a passive pitch, bad input."""
import math
import subprocess
import sys

import pandas as pd
import pytest
from tests.studies._columns import check_folder

from studies import prescribed


def test_table_iv_column_prints_ours_beside_the_paper(tmp_path, capsys):
    out = tmp_path / "prescribed"
    assert prescribed.main(["--kinematics", "table_iv:A3", "--quick", "--out", str(out)]) == 0
    row = pd.read_csv(out / "prescribed.csv").iloc[0]
    assert row.status == "ok" and row.passive == "none" and row.C_in == 21
    assert row.L_paper == 1 and row.PL_paper == pytest.approx(0.3306)
    assert abs(row.energy_balance) < 1e-9 and row.L > 0 and row.PL > 0
    text = capsys.readouterr().out
    assert "paper 1.0000" in text and "PL [s/m]: ours" in text
    check_folder(tmp_path, "prescribed")
    assert (out / "wingbeat.png").is_file() and (out / "fingerprint.json").is_file()


@pytest.mark.slow
def test_free_pitch_is_periodic_and_described(tmp_path):
    out = tmp_path / "prescribed"
    assert prescribed.main(["--kinematics", "table_iv:B2", "--free", "psi", "--quick", "--out", str(out)]) == 0
    row = pd.read_csv(out / "prescribed.csv").iloc[0]
    assert row.status == "ok" and row.passive == "psi"
    assert row.periodicity_residual < 1e-6 and 0 < row.max_floquet_modulus < 1
    assert abs(row.energy_balance) < 1e-5
    assert not math.isnan(row.psi_amplitude_deg)
    check_folder(tmp_path, "prescribed")


@pytest.mark.parametrize("args, message", [
    (["--kinematics", "table_iv:Z9"], "no Table IV case"),
    (["--kinematics", "table_iv:A3", "--free", "phi", "--free", "theta", "--free", "psi"], "leaves no angle"),
    (["--kinematics", "no_such_file.csv"], "neither a known motion"),
    (["--kinematics", "table_iv:A3", "--k-r", "-1"], "--k-r"),
    (["--kinematics", "table_iv:A3", "--c-in", "nan"], "--c-in"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, message):
    out = tmp_path / "x"
    proc = subprocess.run([sys.executable, "-m", "studies.prescribed", *args, "--out", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert not out.exists()
