"""Figures 8 and 9 of the stiffness studies and the methods' PL against wall time (``studies.category``).

Each function draws one figure from results already computed (``optima.csv`` frames, one
wingbeat per case, ``ocp.optimize.problem.OptimumResult`` lists), writes it as a PNG through
``studies.atomic.save_figure`` and returns it. Figures are ``matplotlib.figure.Figure``
objects made directly (object API): no backend is chosen and nothing is left open.
"""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib
import matplotlib.ticker as mticker
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from dynamics.geometry import chord_snapshots, tip_path
from ocp.optimize import compare
from ocp.optimize.problem import OptimumResult
from ocp.status import Status
from studies import paper
from studies.atomic import save_figure
from studies.plots import DOWN, LOG_RATIO, SNAPSHOT_STEP, UP, downstroke

CATEGORY_COLOURS = {"A": "tab:blue", "B": "tab:red"}
"""Figure 8: the colour of each category's series."""


def figure_pl_vs_wall_time(collocation: list[OptimumResult], baseline: list[OptimumResult], path: Path,
                           min_lift: float):
    """PL and L against wall time: the baseline's best-so-far curves, the collocation optima as points.

    One colour per C_in, all C_in overlaid on a log time axis; filled markers are feasible
    points (L >= min_lift and amplitudes within bounds), open ones infeasible. Returns the saved figure.
    """
    c_ins = sorted({float(r.C_in) for r in collocation + baseline})
    cmap = matplotlib.colormaps["viridis"]
    colour = {c: cmap(i / max(1, len(c_ins) - 1)) for i, c in enumerate(c_ins)}
    fig = Figure(figsize=(11, 4.6), constrained_layout=True)
    axes = fig.subplots(1, 2)
    for ax, q in zip(axes, ("PL", "L")):
        for r in baseline:
            cur = compare.baseline_curve(r)
            if not cur["wall_s"].size:
                continue
            col = colour[float(r.C_in)]
            ax.step(cur["wall_s"], cur[q], where="post", color=col, lw=1.2)
            f = cur["feasible"]
            ax.plot(cur["wall_s"][f], cur[q][f], "o", color=col, ms=3.5)
            ax.plot(cur["wall_s"][~f], cur[q][~f], "o", mfc="none", color=col, ms=3.5)
        for r in collocation:
            if math.isfinite(r.solve_s) and math.isfinite(getattr(r, q)):
                ax.plot(r.solve_s, getattr(r, q), "*", ms=13, color=colour[float(r.C_in)],
                        mfc=colour[float(r.C_in)] if r.success else "none", mec="k" if r.success else None)
        if q == "L":
            ax.axhline(min_lift, color="k", ls=":", lw=1)
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(mticker.NullFormatter())  # minor labels of a short log range overlap
        ax.set_xlabel("wall time [s] (log)")
        ax.set_ylabel("PL [s/m]" if q == "PL" else "L [-]")
        ax.grid(alpha=0.3, which="both")
    handles = [Line2D([], [], color="grey", lw=1.2, marker="o", ms=3.5, label="ga-nm best so far"),
               Line2D([], [], color="grey", ls="", marker="*", ms=11, label="collocation optimum at its solve time"),
               Line2D([], [], color="grey", ls="", marker="o", mfc="none", label="open: infeasible point"),
               Line2D([], [], color="k", ls=":", label=f"min_lift = {min_lift:g}")]
    handles += [Line2D([], [], color=colour[c], lw=4, label=f"C_in = {c:g}") for c in c_ins]
    fig.legend(handles=handles, loc="outside right center", fontsize=8)
    cat = "/".join(sorted({r.category for r in collocation + baseline}))
    fig.suptitle(f"Category {cat}: PL and L against wall time, GA + Nelder-Mead vs collocation "
                 f"(L >= {min_lift:g}{'' if min_lift == 1 else ', NOT the paper constraint L >= 1'})", fontsize=10)
    save_figure(fig, path, dpi=130)
    return fig


_MIN_REL_SPAN = 0.05
"""Figures 8 and 9: an axis spans at least +-5 % of the value it shows (or +-5 deg of angle), so
that solver noise on a constant (k_s pinned at a bound, 20.0000002 vs 20) is not drawn as a trend."""
_BOUND_REACH = 2.0
"""Figure 8: a Table III bound joins the view when it lies within this many data spans of the data."""
_METHOD_STYLE = {"collocation": ("o", "-"), "ga-nm": ("s", "--")}
"""Figure 8: marker and guide-line style of each method."""


def _status_word(status, method: str = "collocation") -> str:
    """What a row's point is, in words: ``"optimum"`` only for status ``"ok"``."""
    kind = Status.parse(str(status))
    if kind is Status.OK:
        return "optimum"
    if kind is Status.INFEASIBLE:
        # the baseline reports its least-violating point, which need not be the max-L one
        return "infeasible, max-L point" if method != "ga-nm" else "infeasible, least-violating point"
    if kind is Status.FAILED:
        return "failed, not an optimum"
    return str(status).split(":")[0] or "unknown status"


def _span(lo: float, hi: float, log: bool) -> float:
    return math.log10(hi / lo) if log else hi - lo


def _widen(lo: float, hi: float, log: bool) -> tuple[float, float]:
    """``[lo, hi]`` widened to at least +-_MIN_REL_SPAN of its centre."""
    if log:
        c, half = math.sqrt(lo * hi), max(math.sqrt(hi / lo), 1 + _MIN_REL_SPAN)
        return c / half, c * half
    c = 0.5 * (lo + hi)
    half = max(0.5 * (hi - lo), _MIN_REL_SPAN * max(abs(lo), abs(hi)))
    if half == 0:
        half = 1.0  # every value is exactly 0: any unit span reads as "constant"
    return c - half, c + half


def _pad(lo: float, hi: float, log: bool, frac: float = 0.08) -> tuple[float, float]:
    if log:
        f = (hi / lo) ** frac
        return lo / f, hi * f
    d = frac * (hi - lo)
    return lo - d, hi + d


def _log_ticks(ax):
    """Labelled 1, 2, 5 x 10^n (1 x 10^n beyond three decades) as plain numbers, unlabelled minors."""
    lo, hi = ax.get_ylim()
    subs = (1.0, 2.0, 5.0) if math.log10(hi / lo) <= 3 else (1.0,)
    ax.yaxis.set_major_locator(mticker.LogLocator(base=10, subs=subs))
    ax.yaxis.set_major_formatter(mticker.FuncFormatter(lambda v, _: f"{v:g}"))
    ax.yaxis.set_minor_locator(mticker.LogLocator(base=10, subs=np.arange(2, 10)))
    ax.yaxis.set_minor_formatter(mticker.NullFormatter())


def _fit_axis(ax, values, bounds=None, always=()):
    """Set the y range of a Figure 8 panel and draw its Table III ``bounds`` where they are in view.

    The range covers ``values`` and ``always`` (reference lines), at least +-_MIN_REL_SPAN wide;
    a bound within _BOUND_REACH data spans joins it. A bound in view is a dashed line with the
    forbidden side shaded; one out of view is not stretched to, so the data are not squashed:
    the returned panel title names the bounds and which lie outside the view. Logarithmic when
    the values span more than LOG_RATIO.
    """
    v = np.asarray([*values, *always], float)
    v = v[np.isfinite(v)]
    if not v.size and bounds is not None:
        v = np.asarray(bounds, float)  # nothing plotted: show the admissible range
    if not v.size:
        return ""
    log = bool(np.all(v > 0) and v.max() / v.min() > LOG_RATIO)
    lo, hi = _widen(float(v.min()), float(v.max()), log)
    if bounds is not None:
        reach = _BOUND_REACH * _span(lo, hi, log)
        for b in bounds:
            if not (lo <= b <= hi) and (b > 0 or not log) and \
                    _span(min(b, lo), max(b, hi), log) - _span(lo, hi, log) <= reach:
                lo, hi = min(lo, b), max(hi, b)
    lo, hi = _pad(lo, hi, log)
    if log:
        ax.set_yscale("log")
    ax.set_ylim(lo, hi)
    if log:
        _log_ticks(ax)
    else:
        ax.ticklabel_format(axis="y", useOffset=False, style="plain")
    if bounds is None:
        return ""
    b_lo, b_hi = bounds
    away = []
    for b, side in ((b_lo, "min"), (b_hi, "max")):
        if lo <= b <= hi:
            ax.axhline(b, color="0.3", ls="--", lw=1.0, label="Table III bound")
            # the forbidden side, to the far edge of the view
            ax.axhspan(lo if side == "min" else b, b if side == "min" else hi, color="0.5", alpha=0.15,
                       lw=0, label="outside Table III")
        else:
            away.append(f"{side} {'above' if b > hi else 'below'} this view")
    ax.set_ylim(lo, hi)  # the spans must not move the limits
    return f"Table III: {b_lo:g} to {b_hi:g}" + (f" ({', '.join(away)})" if away else "")


def _plot_series(ax, g: pd.DataFrame, q: str, cat: str, method: str) -> list:
    """One category's and method's points of ``q`` against C_in; returns the plotted values.

    Filled markers: optima (status ok); open: infeasible (the best attainable point); x:
    failed rows that still carry a point. A faint line joins every point in C_in order as a
    guide only (hence no legend entry of its own). Rows without a number draw nothing.
    """
    g = g.sort_values("C_in")
    x, y = g["C_in"].to_numpy(float), g[q].to_numpy(float)
    status = g["status"].astype(str)
    fin = np.isfinite(x) & np.isfinite(y)
    colour = CATEGORY_COLOURS.get(cat, "k")
    marker, ls = _METHOD_STYLE.get(method, ("D", ":"))
    if fin.sum() >= 2:
        ax.plot(x[fin], y[fin], ls=ls, color=colour, alpha=0.35, lw=1.2, label="_guide")
    kind = status.map(Status.parse)
    kinds = ((kind == Status.OK).to_numpy(), (kind == Status.INFEASIBLE).to_numpy())
    kinds += (~(kinds[0] | kinds[1]),)
    words = (_status_word("ok"), _status_word("infeasible", method), _status_word("failed"))
    styles = (dict(marker=marker, color=colour), dict(marker=marker, mfc="white", mec=colour, mew=1.5),
              dict(marker="x", color=colour, mew=1.5))
    for kind, word, style in zip(kinds, words, styles):
        m = fin & kind
        if m.any():
            ax.plot(x[m], y[m], ls="none", ms=6, label=f"{cat} {method}: {word}", **style)
    return list(y[fin])


def _methods(df: pd.DataFrame):
    if "method" not in df:
        return [("collocation", df)]  # an optima.csv older than the method column
    return list(df.groupby(df["method"].fillna("collocation").astype(str)))


def figure_optima(frames: dict, path: Path, min_lift: float = 1.0):
    """Figure 8: k_s, k_r, k_d, PL of the optima against C_in, one series per category and method.

    The k panels carry the Table III bounds (``studies.paper.table_iii_bounds``); category A's
    fixed k_d (``studies.paper.K_D_CATEGORY_A``, outside Table III) is stated on the k_d panel
    instead of plotted. The PL panel has the paper's mean PL of each category
    (``studies.paper.MEAN_PL``). Rows with no
    number (failed) are listed in the title. Every legend entry is a plotted series.

    Parameters
    ----------
    frames : dict
        Category (``"A"``, ``"B"``) -> ``optima.csv`` frame (``OPTIMA_COLUMNS``, ``method``).
    path : Path
        Where the PNG goes.
    min_lift : float
        The lift bound the optima were computed with.

    Returns
    -------
    matplotlib.figure.Figure
        The saved figure.
    """
    bounds = paper.table_iii_bounds()
    frames = {c: df for c, df in sorted(frames.items()) if df is not None and len(df)}
    fig = Figure(figsize=(10, 7.2), constrained_layout=True)
    axes = fig.subplots(2, 2, sharex=True)
    units = {"PL": "PL [s/m]", "k_s": "k_s [-]", "k_r": "k_r [-]", "k_d": "k_d [-]"}
    for ax, q in zip(axes.ravel(), ("k_s", "k_r", "k_d", "PL")):
        shown, refs = [], []
        for cat, df in frames.items():
            if q == "k_d" and cat == "A":
                continue  # fixed, not optimized: stated below rather than squashing B's axis
            for method, g in _methods(df):
                shown += _plot_series(ax, g, q, cat, method)
        if q == "PL":
            for cat in frames:
                if cat in paper.MEAN_PL:
                    ax.axhline(paper.MEAN_PL[cat], color=CATEGORY_COLOURS.get(cat, "k"), ls=":", lw=1.3,
                               label=f"paper mean PL {cat} = {paper.MEAN_PL[cat]:g} s/m")
                    refs.append(paper.MEAN_PL[cat])
        title = _fit_axis(ax, shown, bounds.get(q), refs)
        if q == "k_d" and "A" in frames:
            kd = frames["A"]["k_d"].to_numpy(float)
            kd = kd[np.isfinite(kd)]
            value = float(np.median(kd)) if kd.size else paper.K_D_CATEGORY_A
            # in the title, where it cannot cover a point
            title += f"\ncategory A: k_d fixed at {value:g} (no deviation), outside Table III: not plotted"
        if title:
            ax.set_title(title, fontsize=8)
        ax.set_ylabel(units[q])
        ax.grid(alpha=0.3, which="major")
    c_ins = sorted({float(c) for df in frames.values() for c in df["C_in"] if np.isfinite(c)})
    for ax in axes[1]:
        ax.set_xlabel("C_in [-]")
        if 0 < len(c_ins) <= 12:
            ax.set_xticks(c_ins)
    handles, labels = [], []
    for ax in axes.ravel():
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=8)
    missing = []
    for cat, df in frames.items():
        for method, g in _methods(df):
            bad = g[~np.isfinite(g[["k_s", "PL"]].to_numpy(float)).all(axis=1)]
            if len(bad):
                missing.append(f"{cat} {method} at C_in = {', '.join(f'{c:g}' for c in bad['C_in'])}")
    title = (f"Figure 8: optimal stiffnesses and power loading vs C_in, L >= {min_lift:g}"
             f"{' (paper: L >= 1)' if min_lift != 1 else ''}")
    if not frames:
        title += "\nno results"
    if missing:
        title += "\nno point (failed): " + "; ".join(missing)
    fig.suptitle(title, fontsize=10)
    save_figure(fig, path, dpi=130)
    return fig


def _arrow(ax, p0, p1, colour):
    ax.annotate("", xy=p1, xytext=p0, arrowprops=dict(arrowstyle="-|>", color=colour, lw=1.5, mutation_scale=16))


def _path_arrow(ax, xs, ys, mask, colour):
    """An arrow along the path within ``mask``, where ``xs`` advances fastest in its net direction.

    The net direction is the half-stroke's overall travel in stroke angle, so a loop's
    backtracking after a reversal does not set the arrow (it agrees with the chord panel's).
    """
    idx = np.flatnonzero(mask[:-1] & mask[1:])
    if not idx.size:
        return
    dx = np.diff(xs)[idx]
    d = np.sign(dx.sum())
    if d == 0 or not np.any(d * dx > 0):
        return
    i = idx[int(np.argmax(d * dx))]
    _arrow(ax, (xs[i], ys[i]), (xs[i + 1], ys[i + 1]), colour)


def _case_info(entry) -> tuple:
    """(t, x, status, info) of a Figure 9 entry: a 3-tuple (t, x, status) or with an info dict."""
    t, x, status = entry[:3]
    info = dict(entry[3]) if len(entry) > 3 and entry[3] else {}
    return np.asarray(t, float), np.asarray(x, float), str(status), info


def _params_text(info: dict) -> str:
    parts = [f"{k} = {info[k]:.4g}" if abs(info[k]) < 1e4 else f"{k} = {info[k]:.0f}" for k in ("C_in", "k_s", "k_r", "k_d", "L", "PL")
             if isinstance(info.get(k), (int, float)) and math.isfinite(info[k])]
    return ", ".join(parts)


def _tip_panel(ax, case, word, t, x, model, info):
    tip = tip_path(x, model)
    R = model.morphology.R
    stroke = np.degrees(np.arctan2(-tip[0], tip[1]))
    elev = np.degrees(np.arcsin(np.clip(tip[2] / R, -1, 1)))
    down = downstroke(np.mod(t, 1.0))
    # closed loop: each half runs on to the first sample of the next
    nxt = np.r_[np.arange(1, len(t)), 0]
    for mask, colour, label in ((down, DOWN, "downstroke (t_hat mod 1 < 0.5)"), (~down, UP, "upstroke")):
        seg = np.flatnonzero(mask)
        if not seg.size:
            continue
        # a half may wrap around the sample order; split it where its indices jump
        for run in np.split(seg, np.flatnonzero(np.diff(seg) > 1) + 1):
            ii = np.r_[run, nxt[run[-1]]]
            ax.plot(stroke[ii], elev[ii], "-", color=colour, lw=1.6, label=label)
            label = "_" + label
        _path_arrow(ax, np.r_[stroke, stroke[0]], np.r_[elev, elev[0]], np.r_[mask, mask[0]], colour)
    ax.plot(stroke[0], elev[0], "ko", ms=4, label=f"t_hat = {t[0]:g}")
    # equal degrees on both axes, at least +-5 deg: a flat (no deviation) path stays flat,
    # whatever the noise on it
    c = 0.5 * (float(elev.min()) + float(elev.max()))
    ax.update_datalim([(float(stroke.min()), c - 5.0), (float(stroke.max()), c + 5.0)])
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("tip stroke angle [deg]")
    ax.set_ylabel("tip elevation [deg]")
    params = _params_text(info)
    ax.set_title(f"{case}: {word}\nwing-tip path; arrows: direction of travel\n{params}", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")


def _chord_panel(ax, case, word, t, x, model):
    step = max(1, int(round(SNAPSHOT_STEP * len(t))))
    ts, xs = t[::step], x[:, ::step]
    snap = chord_snapshots(xs, model)
    r_hat = snap.r / model.morphology.R
    le, te = snap.leading_edge * 1e3, snap.trailing_edge * 1e3
    down = downstroke(np.mod(ts, 1.0))
    for mask, colour, label in ((down, DOWN, "downstroke"), (~down, UP, "upstroke")):
        for i in np.flatnonzero(mask):
            ax.plot([le[0, i], te[0, i]], [le[1, i], te[1, i]], "-", color=colour, lw=1, label=label)
            label = "_" + label
        if mask.any():
            ax.plot(le[0, mask], le[1, mask], "o", color=colour, ms=2.5, label="_le")
    ax.set_aspect("equal", adjustable="datalim")
    # one arrow per half, above (down) and below (up) the chords, along its net travel
    pts_y = np.r_[le[1], te[1]]
    span_x = float(np.ptp(np.r_[le[0], te[0]])) or snap.chord * 1e3
    for mask, colour, y in ((down, DOWN, pts_y.max() + 0.12 * snap.chord * 1e3),
                            (~down, UP, pts_y.min() - 0.12 * snap.chord * 1e3)):
        idx = np.flatnonzero(mask)
        if idx.size < 2:
            continue
        d = np.sign(le[0, idx[-1]] - le[0, idx[0]])
        if d == 0:
            continue
        c = float(np.mean(le[0, idx]))
        _arrow(ax, (c - d * 0.2 * span_x, y), (c + d * 0.2 * span_x, y), colour)
    # keep the arrow rows inside the box
    ax.update_datalim([(float(np.min(le[0])), pts_y.max() + 0.25 * snap.chord * 1e3),
                       (float(np.max(le[0])), pts_y.min() - 0.25 * snap.chord * 1e3)])
    ax.autoscale_view()
    ax.set_xlabel("stroke arc r phi [mm]")
    ax.set_ylabel("vertical Z [mm]")
    ax.set_title(f"{case}: {word}\nchord at r = {r_hat:.2f} R ({snap.r * 1e3:.2f} mm), every {SNAPSHOT_STEP:g} "
                 f"wingbeat\ndot: leading edge; arrows: direction of travel", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")


def figure_wing(kin: dict, model, path: Path):
    """Figure 9: tip path (stroke vs elevation angle) and chord snapshots of A3 and B3.

    One row per case that has a result: A3, B3, then any other case in ``kin``. A missing A3 or
    B3 gets no row, only a line under the figure's title naming the study that gives it. Each
    panel's title names the case and what its point is (``"optimum"`` only for status ok, e.g.
    ``"B3: infeasible, max-L point"``); the chord snapshots' title gives their span station
    (``dynamics.geometry.chord_snapshots``' default, r2_hat R). Downstroke (t_hat mod 1 < 0.5)
    blue, upstroke red, arrows along the direction of travel.

    Parameters
    ----------
    kin : dict
        Case -> ``(t, x, status)`` or ``(t, x, status, info)`` (``studies.category._load_kinematics``): one
        wingbeat, t [wingbeats], x (3 or 6, N) [rad], info the case's optima.csv row.
    model : dynamics.Model
        Only its morphology and conventions are used.
    path : Path

    Returns
    -------
    matplotlib.figure.Figure
        The saved figure.
    """
    cases = [c for c in ("A3", "B3") if c in kin] + sorted(c for c in kin if c not in ("A3", "B3"))
    # a missing case is one line of text, not a row of empty panels
    missing = [f"{c}: no result beside this folder (run python -m studies.category_{c[0].lower()} with the "
               f"same model, C_in = {paper.TABLE_IV_C_IN[int(c[1:]) - 1]:g} among its --c-in)"
               for c in ("A3", "B3") if c not in kin]
    if cases:
        fig = Figure(figsize=(11, 0.6 + 0.3 * len(missing) + 4.2 * len(cases)), constrained_layout=True)
        axes = fig.subplots(len(cases), 2, squeeze=False)
    else:
        fig, axes = Figure(figsize=(11, 0.6 + 0.3 * len(missing)), constrained_layout=True), []
    for row, case in zip(axes, cases):
        t, x, status, info = _case_info(kin[case])
        word = _status_word(status, info.get("method", "collocation"))
        _tip_panel(row[0], case, word, t, x, model, info)
        _chord_panel(row[1], case, word, t, x, model)
    shown = " and ".join(cases[:2]) if len(cases) <= 2 else ", ".join(cases)
    what = f"wingbeat{'s' if len(cases) > 1 else ''} of {shown}" if cases else "no wingbeat to draw"
    fig.suptitle("\n".join([f"Figure 9: {what} (an optimum only where the title says so)", *missing]),
                 fontsize=11)
    save_figure(fig, path, dpi=130)
    return fig
