"""``python -m studies.continuation``: a quick branch through a torus bifurcation, its curve in two
parameters over a small map, its outputs, and bad input.

The quick run (under ``--reading paper-pitch``, the paper's rotational coefficient, where these
numbers were found) follows R3's wingbeat (k_s = 33.92, k_r = 8, C_in = 21) in k_d from 330 down to 250,
where a complex pair of multipliers leaves the unit circle near k_d = 289.7 (found by the full
k_d run of docs/continuation.md), and continues that torus in (k_d, k_r) over k_r in [7.9, 8.1]:
there the curve runs from k_d ~ 292.7 (k_r = 7.9) to ~ 286.6 (k_r = 8.1). The map it is drawn
over is made up here (``MAP``): six cells whose regions are 3 above the curve (in k_d) and 4
below it, except one cell set to region 1, so that three of its five boundaries are the torus
curve's and two are not.
"""
import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from tests.studies._columns import check_folder

from studies import continuation

MAP_K_R = (7.92, 8.08)
MAP_K_D = (280.0, 290.0, 300.0)
CURVE_K_D = {7.92: 292.1, 8.08: 287.2}
"""Where the torus curve crosses the map's rows (to ~0.1; the cells are 10 apart)."""


def made_up_map(folder):
    rows = []
    for k_r in MAP_K_R:
        for k_d in MAP_K_D:
            region = 3 if k_d > CURVE_K_D[k_r] else 4
            if (k_r, k_d) == (8.08, 300.0):
                region = 1
            rows.append(dict(k_r=k_r, k_d=k_d, k_s=33.92, C_in=21.0, L=0.5, PL=0.07, stroke_amp_deg=100.0,
                             rotation_amp_deg=70.0, deviation_min_deg=-1.0, deviation_max_deg=1.0, region=region,
                             status="ok"))
    folder.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(rows).to_csv(folder / "sweep.csv", index=False)
    return folder


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "continuation"
    grid = made_up_map(tmp_path_factory.mktemp("map"))
    # paper-pitch: the torus's place (289.68, CURVE_K_D, the map) was found with the paper's
    # thin-airfoil rotational coefficient
    assert continuation.main(["--param", "k_d", "--from", "330", "--to", "250", "--quick", "--two-param", "k_r",
                              "--from2", "7.9", "--to2", "8.1", "--kinds", "torus", "--map", str(grid),
                              "--reading", "paper-pitch", "--out", str(out)]) == 0
    return out


def test_quick_branch_and_its_files(quick):
    for name in ("branch.csv", "bifurcations.csv", "branch.png", "curves.csv", "boundaries.csv", "curves.png",
                 "run.json", "fingerprint.json"):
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


def test_the_torus_curve_crosses_the_box(quick):
    curves = pd.read_csv(quick / "curves.csv")
    assert set(curves.curve) == {1} and (curves.kind == "torus").all()
    assert (curves.parameter_1 == "k_d").all() and (curves.parameter_2 == "k_r").all()
    assert (curves.k_s == 33.92).all() and (curves.C_in == 21.0).all()
    # from one edge of the box to the other, through the branch's torus
    assert curves.k_r.iloc[0] == pytest.approx(7.9, abs=1e-12) and curves.k_r.iloc[-1] == pytest.approx(8.1, abs=1e-12)
    assert list(curves.label.fillna("")[[0, len(curves) - 1]]) == ["boundary", "boundary"]
    start = curves[curves.label == "start"].iloc[0]
    assert start.k_r == 8.0 and abs(start.k_d - 289.68) < 0.01
    # every orbit has its pair on the unit circle, is periodic under a separate integration and
    # stable but for the pair: the curve is where the periodic wingbeat loses stability
    assert (abs(curves.critical_abs - 1) < 1e-6).all() and (abs(curves.test) < 1e-7).all()
    assert (curves.check_residual <= 1e-6).all() and (curves.status == "ok").all()
    assert (curves.n_unstable_other == 0).all()
    assert (np.diff(curves.k_r) > 0).all() and (np.diff(curves.k_d) < 0).all()  # k_d falls as k_r grows
    for k_r, k_d in CURVE_K_D.items():
        assert abs(np.interp(k_r, curves.k_r, curves.k_d) - k_d) < 0.2  # k_r increases along it


def test_the_boundary_table_says_which_boundary_the_curve_is(quick):
    table = pd.read_csv(quick / "boundaries.csv")
    assert len(table) == 5  # of the 7 pairs of neighbours, 5 are in different regions
    explained = table[table.boundary == "bifurcation"]
    assert set(zip(explained.k_r_a, explained.k_d_a, explained.k_r_b, explained.k_d_b)) == {
        (7.92, 290.0, 7.92, 300.0), (8.08, 280.0, 8.08, 290.0), (7.92, 290.0, 8.08, 290.0)}
    assert (explained.explained_by == "torus 1").all() and explained.loss_of_stability.all()
    for r in explained.itertuples():
        lo_r, hi_r = sorted((r.k_r_a, r.k_r_b))
        lo_d, hi_d = sorted((r.k_d_a, r.k_d_b))
        assert lo_r <= r.crossing_k_r <= hi_r and lo_d <= r.crossing_k_d <= hi_d
    rest = table[table.boundary != "bifurcation"]
    assert len(rest) == 2 and (rest.region_b.astype(str) == "1").all() and rest.explained_by.isna().all()
    record = json.loads((quick / "run.json").read_text())["two_param"]
    assert record["map"]["explained"] == 3 and record["map"]["not_explained"] == 2
    assert record["curves"][0]["ends"] == ["boundary", "boundary"]


def test_neighbours_and_crossings():
    cells = pd.DataFrame({"k_r": [2.0, 2.0, 4.0, 4.0, 4.0], "k_d": [30.0, 50.0, 30.0, 50.0, 70.0]})
    pairs = {(i, j, axis) for i, j, axis in continuation.neighbour_pairs(cells)}
    # (2, 70) is missing: its would-be neighbours have no pair with it
    assert pairs == {(0, 1, "k_d"), (2, 3, "k_d"), (3, 4, "k_d"), (0, 2, "k_r"), (1, 3, "k_r")}
    poly = [(0.0, 0.0), (1.0, 1.0), (2.0, 0.0)]
    hits = continuation.crossings((0.0, 0.5), (2.0, 0.5), poly)
    assert [(round(t, 12), k, round(u, 12)) for t, k, u in hits] == [(0.25, 0, 0.5), (0.75, 1, 0.5)]
    assert continuation.crossings((0.0, 2.0), (2.0, 2.0), poly) == []
    # closed: the segment back to the first point counts
    assert len(continuation.crossings((1.0, -1.0), (1.0, 0.5), poly, closed=True)) == 1
    assert continuation.crossings((1.0, -1.0), (1.0, 0.5), poly) == []


def test_columns_are_described(quick):
    check_folder(quick.parent, "continuation")


@pytest.mark.parametrize("argv, says", [
    (["--param", "k_x", "--from", "1", "--to", "2"], "is not a parameter"),
    (["--param", "k_d", "--from", "300", "--to", "300"], "must differ"),
    (["--param", "k_d", "--from", "300", "--to", "400", "--fix", "k_d=5"], "continued parameter"),
    (["--param", "k_d", "--from", "-3", "--to", "400"], "must be >= 0"),
    (["--param", "k_d", "--from", "300", "--to", "400", "--fix", "k_q=5"], "--fix expects"),
    (["--param", "C_in", "--from", "10", "--to", "5000"], "at most"),
    (["--param", "k_d", "--from", "300", "--to", "400", "--two-param", "k_x"], "is not a parameter"),
    (["--param", "k_d", "--from", "300", "--to", "400", "--two-param", "k_d"], "must differ"),
    (["--param", "k_d", "--from", "300", "--to", "400", "--two-param", "C_in"], "needs --from2 and --to2"),
    (["--param", "k_d", "--from", "300", "--to", "400", "--two-param", "k_r", "--kinds", "hopf"], "--kinds"),
    (["--param", "k_d", "--from", "300", "--to", "400", "--two-param", "k_r", "--from2", "9", "--to2", "12"],
     "outside --from2/--to2"),
    (["--param", "k_d", "--from", "300", "--to", "400", "--from2", "2"], "needs --two-param"),
    (["--param", "k_d", "--from", "300", "--to", "400", "--two-param", "k_r", "--map", "/nonexistent"],
     "no sweep.csv"),
    (["--param", "k_d", "--from", "300", "--to", "400", "--two-param", "C_in", "--from2", "20", "--to2", "22",
      "--map", "/tmp"], "map is over k_r and k_d"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, argv, says):
    out = tmp_path / "out"
    run = subprocess.run([sys.executable, "-m", "studies.continuation", *argv, "--out", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "python -m studies.continuation" in lines[0] and says in lines[0], run.stderr
    assert not out.exists()


def test_a_pitchfork_of_the_wing_is_located_and_confirmed_by_its_second_branch(tmp_path):
    # the default model: R3's wingbeat in k_d has a branch point at 284.997..285.001 (three runs of
    # docs/continuation.md), inside the stretch where it is unstable (a torus pair outside the
    # circle); no stability changes there, so only its second branch can confirm it
    out = tmp_path / "pitchfork"
    assert continuation.main(["--param", "k_d", "--from", "300", "--to", "272", "--quick", "--kinds", "branch_point",
                              "--out", str(out)]) == 0
    bifs = pd.read_csv(out / "bifurcations.csv")
    assert list(bifs.kind) == ["branch_point"]
    bp = bifs.iloc[0]
    assert bp.located_status == "ok" and bp.value == pytest.approx(285.0, abs=0.01)
    assert abs(bp.critical_abs - 1) < 1e-3 and not bp.stability_change
    assert bool(bp.second_branch) and bool(bp.confirmed)
    # a symmetry-breaking pitchfork: the second branch leaves at (nearly) the same k_d, about one
    # switch step from the first branch's orbit there
    assert bp.second_branch_value == pytest.approx(bp.value, abs=0.01)
    assert 0.5 < bp.second_branch_separation < 2.0
    check_folder(tmp_path, "continuation", out)


def test_the_doubled_orbits_frame_and_its_columns():
    # a doubling known exactly (tests/ocp/continuation/test_mobius.py): the frame the study writes
    # as doubled_branch.csv, every column described
    from ocp.continuation.arclength import ArclengthOptions
    from ocp.continuation.follow import FollowOptions, follow
    from ocp.continuation.periodic import PeriodicOrbitSystem
    from tests.ocp.continuation._systems import mobius
    from tests.studies._columns import dictionary, entries, undescribed, unused

    system = PeriodicOrbitSystem(mobius(), [-0.5], 0, name="k_d")  # named as a stiffness for the frame
    branch = follow(system, np.zeros(2), -0.5, 0.5, FollowOptions(arclength=ArclengthOptions(step=0.05, max_step=0.2)))
    params = {"k_s": 33.92, "k_r": 8.0, "k_d": 1410.0, "C_in": 21.0}
    frame = continuation.doubled_frame(branch, params)
    assert frame is not None and (frame.doubled_from == branch.bifurcations[0].parameter).all()
    assert frame.value.iloc[-1] == pytest.approx(0.5) and frame.stable.all()
    e = entries(dictionary(), "continuation/doubled_branch.csv")
    assert undescribed(e, frame.columns) == [] and unused(e, frame.columns) == []
    lines = continuation.summary_lines(branch, "test")
    assert any("the doubled orbit (doubled_branch.csv)" in line for line in lines)
    no_pd = follow(system, np.zeros(2), -0.5, -0.2)
    assert continuation.doubled_frame(no_pd, params) is None
