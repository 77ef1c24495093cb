"""Smoke test of studies.identify --quick, its outputs against columns.csv, and refused inputs."""
import contextlib
import io
import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from tests.studies._columns import check_folder

from studies import identify


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("identify") / "identify"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        # the shipped target's features were synthesized without added mass and with the paper's
        # thin-airfoil rotational coefficient (the default before 2026-12-21): fit that model
        assert identify.main(["--target", "synthetic_r3", "--quick", "--reading", "paper-pitch",
                              "--set", "added_mass=none", "--out", str(out), "--no-nlp-cache"]) == 0
    return out, printed.getvalue()


def test_quick_run_writes_every_output(quick_run):
    out, printed = quick_run
    for name in ("identified.csv", "features.csv", "orbits.csv", "profiles.csv", "singular_values.csv",
                 "wingbeats.png", "profiles.png", "run.json", "fingerprint.json"):
        assert (out / name).is_file(), name
    check_folder(out.parent, "identify")
    ident = pd.read_csv(out / "identified.csv")
    assert list(ident.quantity) == ["k_r[R3_synthetic]", "k_d[R3_synthetic]"]
    # the shipped target was made by k_r = 8, k_d = 1410 (its source column); the quick mesh recovers them
    truth = {"k_r[R3_synthetic]": 8.0, "k_d[R3_synthetic]": 1410.0}
    for _, r in ident.iterrows():
        assert abs(r.value / truth[r.quantity] - 1) < 0.01, (r.quantity, r.value)
    feats = pd.read_csv(out / "features.csv")
    np.testing.assert_allclose(feats.weighted_residual, (feats.fitted - feats.target_value) / feats.sigma)
    orbits = pd.read_csv(out / "orbits.csv")
    assert (orbits.verdict == "accepted").all()
    prof = pd.read_csv(out / "profiles.csv")
    assert set(prof.quantity) == set(ident.quantity) and (prof.delta_chi2.dropna() >= -1e-9).all()
    run = json.loads((out / "run.json").read_text())
    assert run["rank"] == 2 and run["free"] == ["k_r", "k_d"]
    assert "accepted" in printed


def _refused(args, tmp_path):
    r = subprocess.run([sys.executable, "-m", "studies.identify", *args, "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=120)
    return r.returncode, r.stderr.strip().splitlines()


def test_unknown_feature_is_refused_in_one_line(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("target,feature,value,sigma\nA,stroke_amplitude,70,2\n")
    code, lines = _refused(["--target", str(bad)], tmp_path)
    assert code == 2 and len(lines) == 1
    assert "unknown feature 'stroke_amplitude'" in lines[0] and "line 2" in lines[0]
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("args, says", [
    (["--target", "no_such_file.csv"], "no such file"),
    (["--target", "synthetic_r3", "--free", "rho_air"], "--share"),
    (["--target", "synthetic_r3", "--share", "rho"], "unknown"),
    (["--target", "synthetic_r3", "--profile-points", "1"], "--profile-points"),
])
def test_bad_command_lines_are_refused(tmp_path, args, says):
    code, lines = _refused(args, tmp_path)
    assert code == 2 and len(lines) == 1 and says in lines[0], lines


def test_missing_sigma_and_missing_columns_are_refused(tmp_path):
    for text, says in (("target,feature,value,sigma\nA,L,1.0,\n", "sigma must be a positive"),
                       ("target,feature,value\nA,L,1.0\n", "missing column")):
        path = tmp_path / "t.csv"
        path.write_text(text)
        with pytest.raises(ValueError, match=says):
            identify.read_targets(path)


def test_shipped_targets_parse():
    names = identify.shipped_targets()
    assert {"synthetic_r3", "paper_r3_r4", "fruit_fly"} <= set(names)
    for n in names:
        targets, _ = identify.read_targets(identify.target_path(n))
        assert targets


def _identifier_arguments(monkeypatch, argv) -> dict:
    """The keyword arguments ``studies.identify.main(argv)`` builds its Identifier with (the fit is not run)."""
    seen = {}

    class Stop(Exception):
        pass

    def capture(targets, **kw):
        seen.update(kw)
        raise Stop

    monkeypatch.setattr(identify, "Identifier", capture)
    with pytest.raises(Stop):
        identify.main(argv)
    return seen


def test_the_insect_reaches_the_fit(tmp_path, monkeypatch):
    """--insect is the morphology the Identifier is built with (and run.json's), not Table I's."""
    from dynamics import insects

    seen = _identifier_arguments(monkeypatch, ["--target", "synthetic_r3", "--quick", "--insect", "bumblebee",
                                               "--out", str(tmp_path / "o")])
    assert seen["morphology"] == insects.get("bumblebee")
    assert json.loads((tmp_path / "o" / "fingerprint.json").read_text())["insect"] == "bumblebee"


def test_the_reading_reaches_the_fit_in_both_halves(tmp_path, monkeypatch):
    """--reading literal is the drive of the model and the sine basis of the measured phases."""
    seen = _identifier_arguments(monkeypatch, ["--target", "synthetic_r3", "--quick", "--reading", "literal",
                                               "--set", "lift_wings=1", "--out", str(tmp_path / "o")])
    assert seen["conventions"].drive_reference == "f_squared"
    an = seen["options"].analysis
    assert (an.fourier_basis, an.lift_wings) == ("sin", 1)
    assert seen["options"].verification.transient.analysis == an
    assert json.loads((tmp_path / "o" / "fingerprint.json").read_text())["analysis"]["fourier_basis"] == "sin"
