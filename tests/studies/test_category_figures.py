"""Figures 8 and 9 of the stiffness studies (``studies.plots.category``), on synthetic results: what the
plots must not hide or fake."""
import math
import types

import numpy as np
import pandas as pd
import pytest

from dynamics import Conventions, Morphology
from ocp.optimize.problem import OPTIMA_COLUMNS
from studies import category, paper
from studies.plots import category as plots
from tests.studies._figures import PNG_MAGIC, figure_texts

C_IN = (17.0, 19.0, 21.0, 23.0, 25.0, 27.0)


def optima(cat, k_s, k_r, k_d, PL, status=None, method="collocation"):
    """An optima.csv-like frame: OPTIMA_COLUMNS, method and the extra columns of optima_frame."""
    status = status or ["ok"] * len(C_IN)
    rows = []
    for i, C in enumerate(C_IN):
        row = {c: math.nan for c in OPTIMA_COLUMNS}
        row.update(case=f"{cat}{i + 1}", C_in=C, k_s=k_s[i], k_r=k_r[i], k_d=k_d[i], PL=PL[i],
                   L=1.0 if status[i] == "ok" else 0.9, stable=True, starts="1/1", solve_s=1.0,
                   status=status[i], method=method, max_floquet_modulus=0.5, n_evaluations=10, message="",
                   lift_active=True, max_L=1.2, L_diff=0.0, PL_diff=0.0, periodicity_residual=1e-8)
        rows.append(row)
    return pd.DataFrame(rows)


def category_a():
    # k_s pinned at its lower bound with solver noise on it; k_d fixed outside Table III
    return optima("A", [20.0 + 2e-7 * (i % 2) for i in range(6)], [6.0, 6.2, 6.5, 6.6, 6.8, 7.0],
                  [50000.0] * 6, [0.330, 0.331, 0.332, 0.333, 0.334, 0.335])


def category_b(status=None):
    # k_d over more than a decade: a log panel
    return optima("B", [70.0, 88.0, 102.0, 114.0, 125.0, 135.0], [7.9, 7.4, 6.9, 6.6, 6.3, 6.1],
                  [60.0, 200.0, 700.0, 1500.0, 3000.0, 6500.0], [0.45, 0.44, 0.42, 0.39, 0.38, 0.37], status)


def panels(fig):
    """The four data panels of Figure 8 (k_s, k_r, k_d, PL), in order."""
    axes = [ax for ax in fig.axes if ax.get_ylabel()]
    assert [ax.get_ylabel().split()[0] for ax in axes] == ["k_s", "k_r", "k_d", "PL"]
    return dict(zip(("k_s", "k_r", "k_d", "PL"), axes))


def legend_labels(fig):
    assert len(fig.legends) == 1
    return [t.get_text() for t in fig.legends[0].get_texts()]


def drawn_labels(fig):
    """Labels of every artist with data: lines with a finite point, patches."""
    out = set()
    for ax in fig.axes:
        for line in ax.get_lines():
            y = np.asarray(line.get_ydata(), float)
            if not line.get_label().startswith("_") and np.isfinite(y).any():
                out.add(line.get_label())
        out.update(p.get_label() for p in ax.patches if not p.get_label().startswith("_"))
    return out


@pytest.fixture(scope="module")
def fig8(tmp_path_factory):
    path = tmp_path_factory.mktemp("fig8") / "fig8_optima.png"
    status = ["ok", "ok", "infeasible: max L = 0.9 < 1", "ok", "ok", "ok"]
    fig = plots.figure_optima({"A": category_a(), "B": category_b(status)}, path)
    assert path.read_bytes()[:8] == PNG_MAGIC
    return fig


def test_table_iii_bounds_on_the_k_panels(fig8):
    p = panels(fig8)
    for q in ("k_s", "k_r", "k_d"):
        lo, hi = paper.table_iii_bounds()[q]
        assert f"Table III: {lo:g} to {hi:g}" in p[q].get_title()
    # where a bound is in view it is a dashed line with the forbidden side shaded
    bound_lines = [ln for ln in p["k_s"].get_lines() if ln.get_label() == "Table III bound"]
    assert [ln.get_ydata()[0] for ln in bound_lines] == [20.0, 200.0]
    assert all(ln.get_linestyle() == "--" for ln in bound_lines)
    assert any(pt.get_label() == "outside Table III" for pt in p["k_s"].patches)
    kd_lines = {ln.get_ydata()[0] for ln in p["k_d"].get_lines() if ln.get_label() == "Table III bound"}
    assert kd_lines == set(paper.table_iii_bounds()["k_d"])
    # a bound left out of view is named, not silently dropped
    assert "min below this view" in p["k_r"].get_title() and "max above this view" in p["k_r"].get_title()


def test_category_a_fixed_k_d_is_stated_not_plotted(fig8):
    ax = panels(fig8)["k_d"]
    assert "category A: k_d fixed at 50000" in ax.get_title()
    assert not any(ln.get_label().startswith("A ") for ln in ax.get_lines())
    assert ax.get_ylim()[1] < 50000


def test_legend_is_exactly_the_plotted_series(fig8):
    labels = legend_labels(fig8)
    assert len(labels) == len(set(labels))
    assert set(labels) == drawn_labels(fig8)
    assert "B collocation: infeasible, max-L point" in labels
    assert "A collocation: optimum" in labels and "B collocation: optimum" in labels


def test_no_legend_entry_without_points(tmp_path):
    fig = plots.figure_optima({"A": category_a(), "B": category_b()}, tmp_path / "f.png")
    labels = legend_labels(fig)
    assert not any("infeasible" in lab or "failed" in lab for lab in labels)
    assert set(labels) == drawn_labels(fig)


def test_failed_rows_without_numbers_are_named_not_plotted(tmp_path):
    b = category_b(["ok"] * 4 + ["failed: no max-L start converged"] * 2)
    b.loc[4:, ["k_s", "k_r", "k_d", "PL", "L"]] = math.nan
    fig = plots.figure_optima({"B": b}, tmp_path / "f.png")
    assert "no point (failed): B collocation at C_in = 25, 27" in fig._suptitle.get_text()
    assert not any("failed" in lab for lab in legend_labels(fig))


def test_constant_series_keeps_a_minimum_span(fig8, tmp_path):
    # k_s of A is 20 + 2e-7 of noise: alone, nothing else widens its axis
    for fig in (fig8, plots.figure_optima({"A": category_a()}, tmp_path / "a.png")):
        ax = panels(fig)["k_s"]
        lo, hi = ax.get_ylim()
        assert hi - lo >= 2 * 0.05 * 20.0
        fig.draw_without_rendering()
        assert not ax.yaxis.get_major_formatter().get_offset()


def test_constant_pl_keeps_a_minimum_span(tmp_path):
    a = category_a()
    a["PL"] = 0.4 + 1e-9 * np.arange(6)
    fig = plots.figure_optima({"A": a}, tmp_path / "f.png")
    lo, hi = panels(fig)["PL"].get_ylim()
    assert hi - lo >= 2 * 0.05 * 0.4
    # the paper's mean PL of A stays in view
    assert lo <= paper.MEAN_PL["A"] <= hi
    assert any(ln.get_ydata()[0] == paper.MEAN_PL["A"] for ln in panels(fig)["PL"].get_lines())


def test_log_axis_has_readable_labels(fig8):
    ax = panels(fig8)["k_d"]
    assert ax.get_yscale() == "log"
    fig8.draw_without_rendering()
    lo, hi = ax.get_ylim()
    shown = [t for t in ax.get_yticklabels() if lo <= t.get_position()[1] <= hi]
    texts = [t.get_text() for t in shown]
    assert len(texts) >= 3 and all(texts) and len(set(texts)) == len(texts)
    # plain numbers, 1-2-5 per decade
    values = [float(s) for s in texts]
    assert all(round(v / 10 ** math.floor(math.log10(v))) in (1, 2, 5) for v in values)
    boxes = sorted((t.get_window_extent() for t in shown), key=lambda b: b.y0)
    assert all(b1.y0 >= b0.y1 - 0.5 for b0, b1 in zip(boxes, boxes[1:]))
    assert not any(t.get_text() for t in ax.yaxis.get_minorticklabels())


def test_linear_panels_when_the_values_span_less_than_a_decade(fig8):
    p = panels(fig8)
    assert p["k_s"].get_yscale() == p["k_r"].get_yscale() == p["PL"].get_yscale() == "linear"


# --- Figure 9 -------------------------------------------------------------------------

MODEL = types.SimpleNamespace(morphology=Morphology.fruit_fly(), conventions=Conventions())


def wingbeat(deviation_deg):
    t = np.arange(80) / 80
    w = 2 * np.pi * t
    x = np.vstack([np.radians(55) * np.sin(w - 0.3), np.radians(deviation_deg) * np.sin(2 * w),
                   np.radians(50) * np.cos(w - 0.3)])
    return t, x


def test_figure_9_titles_say_case_status_and_span_station(tmp_path):
    tA, xA = wingbeat(1e-7)  # no deviation, solver noise only
    tB, xB = wingbeat(6.0)
    kin = {"A3": (tA, xA, "ok", {"method": "collocation", "C_in": 21.0, "k_s": 20.0, "k_r": 6.5,
                                 "k_d": 50000.0, "L": 1.0, "PL": 0.33}),
           "B3": (tB, xB, "infeasible: max L = 0.9 < 1")}
    path = tmp_path / "fig9_wing.png"
    fig = plots.figure_wing(kin, MODEL, path)
    assert path.read_bytes()[:8] == PNG_MAGIC
    station = f"r = {MODEL.morphology.r2_hat:.2f} R"
    titles = [ax.get_title() for ax in fig.axes]
    assert len(titles) == 4
    a_tip, a_chord, b_tip, b_chord = titles
    for t in (a_tip, a_chord):
        assert t.startswith("A3: optimum")
    for t in (b_tip, b_chord):
        assert t.startswith("B3: infeasible, max-L point") and "optimum" not in t
    assert station in a_chord and station in b_chord
    assert "k_d = 50000" in a_tip
    assert "A3 and B3" in fig._suptitle.get_text()
    # the stroke direction: an arrow on every panel, each half-stroke coloured and in the legend
    for ax in fig.axes:
        arrows = [t for t in ax.texts if getattr(t, "arrow_patch", None) is not None]
        assert len(arrows) == 2
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert labels[0].startswith("downstroke") and "upstroke" in labels
    # a flat tip path stays flat: its elevation axis is not stretched over the noise
    fig.draw_without_rendering()
    lo, hi = fig.axes[0].get_ylim()
    assert hi - lo >= 10.0


def test_figure_9_says_what_is_missing(tmp_path):
    t, x = wingbeat(6.0)
    path = tmp_path / "f.png"
    fig = plots.figure_wing({"B3": (t, x, "failed: the optimum did not pass the checks")}, MODEL, path)
    assert path.read_bytes()[:8] == PNG_MAGIC
    # only the row that exists: no blank panels for A3
    titles = [ax.get_title() for ax in fig.axes]
    assert len(titles) == 2 and all(t.startswith("B3: failed, not an optimum") for t in titles)
    assert all(ax.axison and ax.lines for ax in fig.axes)
    # A3's absence is one line under the title, naming the study that gives it
    lines = fig._suptitle.get_text().splitlines()
    assert lines[0].startswith("Figure 9: wingbeat of B3")
    assert lines[1].startswith("A3: no result beside this folder (run python -m studies.category_a with the same model")
    assert sum("A3" in text for text in figure_texts(fig)) == 1
    assert fig.get_size_inches()[1] < 6.0  # one row high, not two


def test_figure_9_with_b3_missing_names_category_b(tmp_path):
    t, x = wingbeat(1e-7)
    fig = plots.figure_wing({"A3": (t, x, "ok")}, MODEL, tmp_path / "f.png")
    assert [ax.get_title().split("\n")[0] for ax in fig.axes] == ["A3: optimum"] * 2
    lines = fig._suptitle.get_text().splitlines()
    assert len(lines) == 2 and "python -m studies.category_b" in lines[1] and lines[1].startswith("B3: no result")


def test_figure_9_with_neither_case_is_only_the_note(tmp_path):
    path = tmp_path / "f.png"
    fig = plots.figure_wing({}, MODEL, path)
    assert path.read_bytes()[:8] == PNG_MAGIC
    assert not fig.axes
    text = fig._suptitle.get_text()
    assert "studies.category_a" in text and "studies.category_b" in text


def test_load_kinematics_gives_time_order_and_the_optima_row(tmp_path):
    t, x = wingbeat(6.0)
    order = np.random.default_rng(0).permutation(t.size)
    pd.DataFrame(dict(case="B3", method="collocation", status="ok", t=t[order], phi_rad=x[0, order],
                      theta_rad=x[1, order], psi_rad=x[2, order])).to_csv(tmp_path / "kinematics.csv", index=False)
    category_b().to_csv(tmp_path / "optima.csv", index=False)
    t2, x2, status, info = category._load_kinematics(tmp_path, "B3")
    assert status == "ok" and np.array_equal(t2, t) and np.allclose(x2, x)
    assert info["k_s"] == 102.0 and info["C_in"] == 21.0 and info["method"] == "collocation"
    assert category._load_kinematics(tmp_path, "A3") is None
