"""``python -m studies.continuation``: a quick branch through a torus bifurcation, its outputs, and bad input.

The quick run follows R3's wingbeat (k_s = 33.92, k_r = 8, C_in = 21) in k_d from 330 down to 250,
where a complex pair of multipliers leaves the unit circle near k_d = 289.7 (found by the full
k_d run of docs/continuation.md).
"""
import subprocess
import sys

import pandas as pd
import pytest
from tests.studies._columns import check_folder

from studies import continuation


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "continuation"
    assert continuation.main(["--param", "k_d", "--from", "330", "--to", "250", "--quick", "--out", str(out)]) == 0
    return out


def test_quick_branch_and_its_files(quick):
    for name in ("branch.csv", "bifurcations.csv", "branch.png", "run.json", "fingerprint.json"):
        assert (quick / name).is_file(), name
    branch = pd.read_csv(quick / "branch.csv")
    assert branch.value.iloc[0] == pytest.approx(330.0) and branch.value.iloc[-1] == pytest.approx(250.0)
    assert (branch.parameter == "k_d").all() and (branch.k_d == branch.value).all()
    assert (branch.k_s == 33.92).all() and (branch.C_in == 21.0).all()
    assert (branch.check_residual <= 1e-6).all() and (branch.status == "ok").all()
    # stable above the torus, unstable below
    computed = branch[branch.label.isna()]
    assert computed[computed.value > 290].stable.all() and not computed[computed.value < 289].stable.any()


def test_the_torus_is_located_and_confirmed(quick):
    bifs = pd.read_csv(quick / "bifurcations.csv")
    torus = bifs[bifs.kind == "torus"]
    assert len(torus) == 1
    t = torus.iloc[0]
    assert 285 < t.value < 295 and abs(t.critical_abs - 1) < 1e-6 and abs(t.critical_im) > 0.1
    assert bool(t.confirmed) and t.before_observed == "decays" and t.after_observed == "grows"
    # the located orbit is a row of the branch, periodic under a separate integration
    row = pd.read_csv(quick / "branch.csv").query("label == 'torus'")
    assert len(row) == 1 and row.check_residual.iloc[0] <= 1e-6 and abs(row.max_modulus.iloc[0] - 1) < 1e-6


def test_columns_are_described(quick):
    check_folder(quick.parent, "continuation")


@pytest.mark.parametrize("argv, says", [
    (["--param", "k_x", "--from", "1", "--to", "2"], "is not a parameter"),
    (["--param", "k_d", "--from", "300", "--to", "300"], "must differ"),
    (["--param", "k_d", "--from", "300", "--to", "400", "--fix", "k_d=5"], "continued parameter"),
    (["--param", "k_d", "--from", "-3", "--to", "400"], "must be >= 0"),
    (["--param", "k_d", "--from", "300", "--to", "400", "--fix", "k_q=5"], "--fix expects"),
    (["--param", "C_in", "--from", "10", "--to", "5000"], "at most"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, argv, says):
    out = tmp_path / "out"
    run = subprocess.run([sys.executable, "-m", "studies.continuation", *argv, "--out", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "python -m studies.continuation" in lines[0] and says in lines[0], run.stderr
    assert not out.exists()
