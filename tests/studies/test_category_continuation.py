"""``--strategy continuation`` of ``studies.category_a/b``: its files (branches.csv, summary.json's
``continuation``, category B's branches_pl.png) on a closed-form fake, the refusal, and one quick
run of the real study."""
import json
import math
import subprocess
import sys
from dataclasses import replace
from types import SimpleNamespace

import pandas as pd
import pytest

from ocp.continuation.optima import Candidate, follow_category
from ocp.status import Outcome, Status
from studies import category, category_b
from studies.plots.optima import figure_branches
from tests.studies._columns import dictionary, entries, json_keys, undescribed, unused
from tests.studies._figures import PNG_MAGIC, figure_texts


class Basins:
    """Two optima in closed form: W (k_d 60, PL = 0.84 - 0.02 C) turned down by the checks above
    C_in = 22, S (k_d 6000, PL = 0.45) everywhere; they cross at C_in = 19.5."""

    def optimum(self, C, w):
        pl, kd = (0.84 - 0.02 * C, 60.0) if w else (0.45, 6000.0)
        ok = not w or C <= 22.0
        return Candidate(C, Outcome(Status.OK) if ok else Outcome(Status.REJECTED, "unstable (max |mu| = 1.1 > 0.98)"),
                         dict(k_s=10 + 2 * C, k_r=5.0, k_d=kd), PL=pl, L=1.0, verified=ok, ipopt_solves=1,
                         max_floquet_modulus=0.5 if ok else 1.1,
                         payload=SimpleNamespace(case=f"X@{C:g}", C_in=C, basin="W" if w else "S"))

    def seed(self, C, case, previous=()):
        return max([self.optimum(C, False)] + ([self.optimum(C, True)] if C <= 22 else []), key=lambda c: c.PL)

    def step(self, C, start):
        return self.optimum(C, start.k_d < 1000)

    def finish(self, rows):
        return rows


@pytest.fixture(scope="module")
def cont():
    # --follow-rejected: W is followed past the checks
    return follow_category(Basins(), [17.0, 19.0, 21.0, 23.0, 25.0],
                           options=replace(category.CONTINUATION_OPTIONS, follow_rejected=True))


def test_branches_csv_columns_are_the_records_and_all_described(cont):
    frame = category.branches_frame(cont)
    assert list(frame.columns) == list(category.BRANCH_COLUMNS)
    assert set(frame.columns) == set(cont.rows()[0])
    w = frame[frame["branch"] == cont.branches[0].name]
    # W followed past the checks (unverified above 22) to 25: the study's option
    assert w["C_in"].tolist()[:4] == [17.0, 19.0, 21.0, 22.0] and w["C_in"].tolist()[-1] == 25.0
    assert w.loc[w["target"], "C_in"].tolist() == [17.0, 19.0, 21.0, 23.0, 25.0]
    assert list(w["verified"]) == [c <= 22.0 for c in w["C_in"]]
    assert frame["selected"].sum() == 5 and frame.loc[frame["selected"], "verified"].all()
    e = entries(dictionary(), "category_b/branches.csv")
    assert not undescribed(e, frame.columns) and not unused(e, frame.columns)


def test_summary_continuation_keys_are_described(cont):
    s = category.continuation_summary(cont)
    assert s["ipopt_solves"] == cont.ipopt_solves
    (x,) = s["crossings"]
    assert x["C_in"] == pytest.approx(19.5) and x["verified"] and x["above"] == cont.branches[1].name
    ((c0, c1, after),) = s["branches"][0]["verification_changes"]
    assert c0 == 22.0 and 22.0 < c1 < 22.2 and after is False
    keys = json_keys({"continuation": json.loads(json.dumps(s))})
    assert not undescribed(entries(dictionary(), "category_b/summary.json"), keys)
    text = category.continuation_text(cont)
    assert "crossing: " in text and f"turned down by the checks between C_in = 22 and {c1:.6g}" in text


def test_figure_marks_the_crossing(cont, tmp_path):
    frame = category.branches_frame(cont)
    fig = figure_branches(frame, cont.crossings, tmp_path / "b.png", title="category B")
    assert (tmp_path / "b.png").read_bytes()[:8] == PNG_MAGIC
    texts = figure_texts(fig)
    assert "cross C_in = 19.5" in texts
    assert any("crossing at C_in = 19.5" in t for t in texts)
    assert fig.axes[1].get_yscale() == "log"  # k_d 60 and 6000: two decades


@pytest.mark.parametrize("args, msg", [(["--method", "ga-nm", "--strategy", "continuation"], "--strategy continuation"),
                                       (["--follow-rejected"], "--follow-rejected")])
def test_continuation_options_out_of_place_are_refused_in_one_line(tmp_path, args, msg):
    proc = subprocess.run([sys.executable, "-m", "studies.category_b", "--out", str(tmp_path / "b"), *args],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and msg in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "studies.category_b" in proc.stderr


def test_the_default_strategy_leaves_the_run_settings_as_they_were(tmp_path):
    _, args = category.parse("B", ["--out", str(tmp_path / "ms"), "--quick"])
    record = json.loads((tmp_path / "ms" / "fingerprint.json").read_text())
    assert args.strategy == "multistart" and "strategy" not in json.dumps(record)
    category.parse("B", ["--out", str(tmp_path / "c"), "--quick", "--strategy", "continuation"])
    assert '"strategy": "continuation"' in (tmp_path / "c" / "fingerprint.json").read_text()


@pytest.mark.slow
def test_quick_study_with_continuation_writes_the_same_tables_and_the_branches(tmp_path):
    from tests.studies._columns import check_folder
    out = tmp_path / "category_b"
    assert category_b.main(["--out", str(out), "--quick", "--strategy", "continuation", "--no-threshold"]) == 0
    for name in ("optima.csv", "table_iv.csv", "kinematics.csv", *category.FIGURES, *category.CONTINUATION_FILES):
        assert (out / name).is_file(), name
    assert (out / "branches_pl.png").read_bytes()[:8] == PNG_MAGIC
    opt = pd.read_csv(out / "optima.csv")
    assert list(opt["case"]) == ["B2", "B3"] and (opt["status"] == "ok").all()
    branches = pd.read_csv(out / "branches.csv")
    # the rows are the branches' selected points (collocation numbers there, refined in optima.csv)
    sel = branches[branches["selected"]].sort_values("C_in")
    assert sel["C_in"].tolist() == [19.0, 21.0] and sel["verified"].all()
    assert (abs(sel["PL"].to_numpy() - opt["PL"].to_numpy()) < 5e-3).all()
    assert sel["seed"].tolist() == [True, False]  # the multi-start at the first C_in only
    table = pd.read_csv(out / "table_iv.csv", index_col="row")
    assert list(table.columns) == ["B2", "B3"]
    s = json.loads((out / "summary.json").read_text())
    assert s["continuation"]["ipopt_solves"] == int(branches.groupby("branch")["ipopt_solves"].sum().sum())
    assert json.loads((out / "run.json").read_text())["strategy"] == "continuation"
    check_folder(None, "category", out)
    assert math.isfinite(s["continuation"]["wall_s"])
