"""studies.sweep: the --quick map into a tmp dir, resume, and one-line errors on bad arguments."""
import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from dynamics import Conventions, build_model
from ocp import ShootingOptions
from ocp.parallel.grid import COLUMNS
from ocp.parallel.store import recorded_model
from ocp.parallel.sweep import case_row
from ocp.simulate.rk4 import SweepOptions, SweepSimulator
from studies.regions import classify_regions
from studies import paper
from studies.sweep import QUICK_SHOOTING, main
from tests.studies._figures import PNG_MAGIC

TWO_CASES = ["--k-r", "8", "8", "1", "--k-d", "70", "1410", "1340"]
"""A 1 x 2 map (k_r = 8; k_d = 70, 1410): the smallest one that gives both of two workers a case."""


def test_quick_smoke(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["--quick", "--out", str(out), "--workers", "1"]) == 0
    for name in ("sweep.csv", "regions.csv", "representative.csv", "figure4.png", "run.json"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    text = capsys.readouterr().out
    df = pd.read_csv(out / "sweep.csv")
    assert ("L = 1 contour absent" in text) == bool(df.L.max() < 1)
    # the last line names what was written: every result file there, nothing that is not
    last = text.strip().splitlines()[-1]
    assert last.startswith(f"wrote {out}/")
    named = last[len(f"wrote {out}/"):].split(", ")
    on_disk = {p.name for p in out.iterdir() if p.is_file() and not p.name.startswith(".")}
    assert len(named) == len(set(named)) and set(named) == on_disk - {"fingerprint.json"}
    assert {"sweep.csv", "regions.csv", "representative.csv", "figure4.png", "run.json"} <= set(named)
    # a failed representative case (R1 leaves the model's range) prints '-', not nan
    assert "NaN" not in text and " nan " not in text

    assert list(df.columns) == list(COLUMNS)
    assert len(df) == 9 and not df.duplicated(["k_r", "k_d", "k_s", "C_in"]).any()
    assert set(df.k_r) == {2.0, 8.0, 14.0} and set(df.k_d) == {70.0, 740.0, 1410.0}
    # under the paper-implied drive the soft corners of the quick map spin past the stroke range:
    # those rows fail and say so; every ok row is finite
    ok = df.status == "ok"
    assert ok.sum() >= 3 and df.status[~ok].str.startswith("failed: left the model's range").all()
    assert np.isfinite(df.loc[ok, ["L", "PL"]].to_numpy()).all() and df.region[~ok].isna().all()
    # the stored regions are the rule applied to the stored numbers
    assert [("" if pd.isna(r) else r) for r in df.region] == classify_regions(df.to_dict("records"))

    # a stored row is the simulator's answer for that case
    sim = SweepSimulator(options=SweepOptions(shooting=ShootingOptions(**QUICK_SHOOTING)))
    row = df[(df.k_r == 8) & (df.k_d == 1410)].iloc[0]
    res = sim.run(33.92, 8, 1410, 21)
    assert row.L == pytest.approx(res.L, rel=1e-12)
    assert row.stroke_amp_deg == pytest.approx(np.degrees(res.stroke_amp), rel=1e-12)

    regions = pd.read_csv(out / "regions.csv")
    assert regions.share.sum() == pytest.approx(1.0)
    assert regions.n_cases.sum() == 9
    for reg in (1, 2, 3, 4):
        n = int(regions.loc[regions.region.astype(str) == str(reg), "n_cases"].iloc[0])
        assert n == int((df.region == reg).sum())

    reps = pd.read_csv(out / "representative.csv").set_index("case")
    table = paper.table_ii()
    assert list(reps.index) == ["R1", "R2", "R3", "R4"]
    np.testing.assert_allclose(reps.L_paper, table.L)
    np.testing.assert_allclose(reps.L_diff, reps.L - reps.L_paper)
    np.testing.assert_allclose(reps.PL_diff, reps.PL - reps.PL_paper)
    assert bool(reps.loc["R1", "on_grid"]) and not bool(reps.loc["R4", "on_grid"])
    assert reps.loc["R3", "L"] == pytest.approx(row.L, rel=1e-12)
    assert reps.loc["R3", "stroke_amp_deg_paper"] == paper.R3_KINEMATICS["stroke_amp_deg"]
    assert reps.loc["R3", "stroke_amp_deg_diff"] == pytest.approx(
        reps.loc["R3", "stroke_amp_deg"] - paper.R3_KINEMATICS["stroke_amp_deg"])
    assert np.isnan(reps.loc["R2", "stroke_amp_deg_paper"])

    record = json.loads((out / "run.json").read_text())
    assert record["study"] == "sweep" and record["sweep"]["n_computed"] == 9
    assert record["reading"] == "paper-implied" and record["insect"] == "fruit_fly"
    assert record["conventions"] == json.loads(json.dumps(Conventions().as_dict()))
    assert record["L_equals_1_contour"] == bool(df.L.min() <= 1 <= df.L.max())

    # the same command again resumes: nothing recomputed, nothing duplicated
    assert main(["--quick", "--out", str(out), "--workers", "1"]) == 0
    again = json.loads((out / "run.json").read_text())["sweep"]
    assert (again["n_resumed"], again["n_computed"]) == (9, 0)
    pd.testing.assert_frame_equal(pd.read_csv(out / "sweep.csv"), df)


def test_quick_stopped_then_resumed_matches_one_run(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["--quick", "--out", str(a), "--workers", "1", "--k-d", "70", "740", "670"]) == 0
    assert main(["--quick", "--out", str(b), "--workers", "1", "--k-d", "70", "740", "670", "--max-cases", "4"]) == 0
    assert len(pd.read_csv(b / "sweep.csv")) == 4 and not (b / "regions.csv").exists()
    # rows that are not finished cases: the last one cut by a kill (but ending in a
    # newline), one with its status lost; both are computed again, the other two kept
    lines = (b / "sweep.csv").read_text().splitlines()
    lines[-1] = lines[-1].rsplit(",", 5)[0]
    lines[-2] = lines[-2].rsplit(",", 1)[0] + ","
    (b / "sweep.csv").write_text("\n".join(lines) + "\n")
    capsys.readouterr()
    assert main(["--quick", "--out", str(b), "--workers", "1", "--k-d", "70", "740", "670", "--progress"]) == 0
    captured = capsys.readouterr()
    assert "2 resumed, 4 computed" in captured.out
    assert "6/6" in captured.err and "100%" in captured.err  # the forced tqdm bar
    key = ["k_r", "k_d"]
    da = pd.read_csv(a / "sweep.csv").sort_values(key).reset_index(drop=True)
    db = pd.read_csv(b / "sweep.csv").sort_values(key).reset_index(drop=True)
    assert len(db) == 6
    pd.testing.assert_frame_equal(da, db)


def _rows(out):
    return pd.read_csv(out / "sweep.csv").set_index(["k_r", "k_d"]).sort_index()


def _check_literal_map(out, scheme):
    """The map in ``out`` is the literal model's, case by case, and is recorded as such."""
    literal = Conventions.reading("literal")
    options = SweepOptions(scheme=scheme, shooting=ShootingOptions(**QUICK_SHOOTING))
    ours = SweepSimulator(build_model(literal), options)
    default = SweepSimulator(options=options)
    rows = _rows(out)
    assert len(rows) == 2 and (rows.status == "ok").all()
    for (k_r, k_d), row in rows.iterrows():
        expected, other = ours.run(33.92, k_r, k_d, 21), default.run(33.92, k_r, k_d, 21)
        assert row.L == pytest.approx(expected.L, rel=1e-12) and row.PL == pytest.approx(expected.PL, rel=1e-12)
        # the default model's case differs, or leaves the model's range where the literal one does not
        assert not other.success or abs(other.L - expected.L) > 0.1 * abs(expected.L)
    record = json.loads((out / "run.json").read_text())
    assert record["reading"] == "literal"
    assert record["conventions"] == json.loads(json.dumps(literal.as_dict()))
    assert recorded_model(out / "sweep.csv")["conventions"] == record["conventions"]
    # off-grid representative cases are simulated here, with the same model
    r4 = paper.table_ii().loc["R4"]
    reps = pd.read_csv(out / "representative.csv").set_index("case")
    assert reps.loc["R4", "L"] == pytest.approx(ours.run(r4.k_s, r4.k_r, r4.k_d, r4.C_in).L, rel=1e-12)


@pytest.fixture(scope="module")
def literal_pool_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep_literal") / "run"
    assert main(["--quick", "--out", str(out), "--workers", "2", "--scheme", "cvodes", "--reading", "literal",
                 *TWO_CASES]) == 0
    return out


def test_pool_workers_run_the_chosen_model(literal_pool_run):
    # with --workers 2 every case is computed in a spawned worker process (one chunk each)
    assert json.loads((literal_pool_run / "run.json").read_text())["sweep"]["workers"] == 2
    _check_literal_map(literal_pool_run, "cvodes")


def test_a_map_of_another_model_is_not_resumed(literal_pool_run):
    before = (literal_pool_run / "sweep.csv").read_text()
    # refused before any computing: the folder's fingerprint names another model
    with pytest.raises(SystemExit) as err:
        main(["--quick", "--out", str(literal_pool_run), "--workers", "1", "--scheme", "cvodes", *TWO_CASES])
    assert err.value.code == 2
    assert (literal_pool_run / "sweep.csv").read_text() == before


@pytest.mark.slow
def test_dask_workers_run_the_chosen_model(tmp_path):
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "run"
    # processes=True: the worker is another process, so the model must travel with the chunks
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        assert main(["--quick", "--out", str(out), "--executor", "dask", "--scheduler", cluster.scheduler_address,
                     "--scheme", "cvodes", "--set", "drive_reference=f_squared",
                     "--set", "rotational_coefficient=thin_airfoil", "--set", "fourier_basis=sin", *TWO_CASES]) == 0
    _check_literal_map(out, "cvodes")


@pytest.mark.parametrize("args, words", [
    (["--k-r", "2", "1", "1"], "--k-r: STOP"),
    (["--k-d", "30", "2010", "0"], "--k-d: STEP must be > 0"),
    (["--k-r", "a", "2", "1"], "invalid float"),
    (["--k-d", "30", "2010"], "expected 3 arguments"),
    (["--workers", "0"], "--workers must be >= 1"),
    (["--executor", "dask"], "needs --scheduler"),
    (["--scheduler", "tcp://x:1"], "only used with --executor dask"),
    (["--k-s", "-1"], "--k-s must be"),
    (["--executor", "spark"], "invalid choice"),
])
def test_bad_arguments_exit_2_with_one_line(tmp_path, capsys, args, words):
    with pytest.raises(SystemExit) as err:
        main(args + ["--out", str(tmp_path)])
    assert err.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and words in lines[0]
    assert not (tmp_path / "sweep.csv").exists()


def test_command_line_exit_status(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "studies.sweep", "--k-r", "5", "1", "1", "--out", str(tmp_path)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "STOP" in proc.stderr


@pytest.mark.parametrize("name", [n for n in __import__("dynamics").insects.names() if n != "fruit_fly"])
def test_quick_map_of_every_insect_runs_its_model_and_records_it(tmp_path, name):
    """The fruit fly's quick map is test_quick_smoke; every other registered insect runs here."""
    from dynamics import ModelSpec, insects

    out = tmp_path / name
    assert main(["--quick", "--insect", name, "--out", str(out), "--workers", "1", *TWO_CASES]) == 0
    spec = ModelSpec.for_insect(name)
    run = json.loads((out / "run.json").read_text())
    assert run["insect"] == name and run["model_digest"] == spec.digest()
    assert run["morphology"]["R"] == insects.get(name).R
    assert json.loads((out / "fingerprint.json").read_text())["insect"] == name
    stored = recorded_model(out / "sweep.csv")
    assert stored["insect"] == name and ModelSpec.from_dict(stored) == spec
    # every row is this insect's model: the case recomputed here with its spec
    sim = SweepSimulator(spec.build(), SweepOptions(shooting=ShootingOptions(**QUICK_SHOOTING)))
    rows = pd.read_csv(out / "sweep.csv")
    assert len(rows) == 2
    for _, row in rows.iterrows():
        expected = case_row(sim, (row.k_r, row.k_d, row.k_s, row.C_in))
        assert row.status == expected["status"]
        if row.status == "ok":
            assert row.L == pytest.approx(expected["L"], rel=1e-12)
    # the folder is this insect's: the fruit fly's map is not resumed into it
    before = (out / "sweep.csv").read_text()
    with pytest.raises(SystemExit) as err:
        main(["--quick", "--out", str(out), "--workers", "1", *TWO_CASES])
    assert err.value.code == 2 and (out / "sweep.csv").read_text() == before


# --- Figure 4, on a synthetic map ------------------------------------------------------

def synthetic_map(L_offset=0.0):
    """The quick grid (k_r 2, 8, 14 x k_d 70, 740, 1410), L rising with k_r across 1; one case failed."""
    from studies.regions import region_shares

    rows = []
    for k_r in (2.0, 8.0, 14.0):
        for k_d in (70.0, 740.0, 1410.0):
            row = {c: np.nan for c in COLUMNS}
            row.update(k_r=k_r, k_d=k_d, k_s=33.92, C_in=21.0, L=0.6 + 0.06 * k_r + 1e-4 * k_d + L_offset,
                       PL=0.1 + 0.005 * k_r, status="ok", region=2 if k_r < 8 else 3 if k_d > 1000 else 1)
            rows.append(row)
    rows[0].update(L=np.nan, PL=np.nan, status="failed: left the model's range: stroke -251 deg", region=np.nan)
    df = pd.DataFrame(rows, columns=list(COLUMNS))
    shares = pd.DataFrame(region_shares([("" if pd.isna(r) else int(r)) for r in df.region]))
    reps = paper.table_ii().reset_index()[["case", "k_r", "k_d"]]
    return df, reps, shares


@pytest.fixture(scope="module")
def figure4(tmp_path_factory):
    from studies.sweep import figure

    df, reps, shares = synthetic_map()
    path = tmp_path_factory.mktemp("fig4") / "figure4.png"
    fig = figure(df, reps, shares, path)
    assert path.read_bytes()[:8] == PNG_MAGIC
    return fig, reps


def _luminance(colour):
    from matplotlib.colors import to_rgb

    r, g, b = to_rgb(colour)
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


def test_figure4_case_labels_are_dark_with_a_light_halo(figure4):
    fig, reps = figure4
    for ax in fig.axes[:2]:
        labels = [t for t in ax.texts if t.get_text() in set(reps.case)]
        assert sorted(t.get_text() for t in labels) == ["R1", "R2", "R3", "R4"]
        for t in labels:
            # white text vanished on the blank outside the map's hull; dark text needs a halo (or box)
            # to stay readable on the map's dark end
            assert _luminance(t.get_color()) < 0.2, t.get_text()
            assert t.get_path_effects() or t.get_bbox_patch() is not None, t.get_text()


def test_figure4_every_star_is_drawn_whole(figure4):
    fig, reps = figure4
    fig.canvas.draw()
    for ax in fig.axes[:2]:
        stars = [c for c in ax.collections if len(c.get_offsets()) == len(reps) and np.all(c.get_sizes() >= 100)]
        assert len(stars) == 1
        star = stars[0]
        radius = np.sqrt(star.get_sizes()[0]) / 2 * fig.dpi / 72  # [px]
        box = ax.get_window_extent()
        for x, y in ax.transData.transform(star.get_offsets()):
            assert box.x0 + radius <= x <= box.x1 - radius and box.y0 + radius <= y <= box.y1 - radius
    # R2 (k_r = 14) is on the grid's top row: the view goes beyond it
    assert fig.axes[0].get_ylim()[1] > 14.0


def test_figure4_legend_shows_the_l1_contour_as_drawn(figure4):
    from matplotlib.colors import to_rgba

    fig, _ = figure4
    contours = [c for c in fig.axes[0].collections if list(getattr(c, "levels", [])) == [1.0]]
    assert len(contours) == 1
    line = contours[0]
    legend = fig.axes[1].get_legend()
    labels = [t.get_text() for t in legend.get_texts()]
    entries = [h for h, lab in zip(legend.legend_handles, labels) if lab.startswith("L = 1")]
    assert len(entries) == 1
    assert to_rgba(entries[0].get_color()) == to_rgba(line.get_edgecolor()[0])
    # visible on the light end of the map: not white alone
    assert _luminance(line.get_edgecolor()[0]) < 0.5 or line.get_path_effects()
    assert {"failed", "region 2 (22 %)", "region 1 (44 %)"} <= set(labels)


def test_figure4_without_an_l1_contour_says_so(tmp_path):
    from studies.sweep import figure

    df, reps, shares = synthetic_map(L_offset=-0.9)  # L < 1 everywhere
    fig = figure(df, reps, shares, tmp_path / "f.png")
    labels = [t.get_text() for t in fig.axes[1].get_legend().get_texts()]
    assert not any(lab.startswith("L = 1") for lab in labels)
    assert any(t.get_text().startswith("L = 1 contour absent") for t in fig.axes[0].texts)
