"""The figures of ``studies.continuation``: the bifurcation diagram of a branch (L and PL against the
parameter) and the two-parameter curves over the Figure 4 map.

Drawn from the rows of ``branch.csv`` and ``bifurcations.csv``, or ``curves.csv``,
``boundaries.csv`` and the map's cells, already computed, with matplotlib's object API
(``Figure()``), written through ``studies.atomic.save_figure``.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from studies.atomic import save_figure

MARKERS = {"fold": ("o", "tab:red"), "branch_point": ("s", "tab:purple"), "period_doubling": ("D", "tab:orange"),
           "torus": ("^", "tab:green")}
"""Bifurcation kind -> (marker, colour)."""


def stability_runs(stable) -> list[tuple[int, int, bool]]:
    """``(start, stop, stable)`` of each run of equal stability (``stop`` inclusive: the runs share
    their end points, so that the curve is drawn unbroken)."""
    s = list(np.asarray(stable, dtype=bool))
    runs, start = [], 0
    for i in range(1, len(s) + 1):
        if i == len(s) or s[i] != s[start]:
            runs.append((start, min(i, len(s) - 1), s[start]))
            start = i
    return runs


def plot_branch(branch: pd.DataFrame, bifurcations: pd.DataFrame, name: str, path, log: bool = False,
                title: str = ""):
    """L and PL [s/m] against the parameter ``name``: stable orbits solid, unstable dashed,
    each bifurcation marked by its kind.

    Parameters
    ----------
    branch : DataFrame
        ``branch.csv``'s rows in branch order (columns ``value``, ``L``, ``PL``, ``stable``).
    bifurcations : DataFrame
        ``bifurcations.csv``'s rows (``kind``, ``value``, ``L``, ``PL``, ``confirmed``).
    log : bool
        Logarithmic parameter axis.

    Returns
    -------
    matplotlib.figure.Figure
        The saved figure.
    """
    fig = Figure(figsize=(7, 6.5))
    axes = fig.subplots(2, 1, sharex=True)
    for ax, col, label in ((axes[0], "L", "L [-]"), (axes[1], "PL", "PL [s/m]")):
        x, y = branch["value"].to_numpy(float), branch[col].to_numpy(float)
        drawn = set()
        for a, b, st in stability_runs(branch["stable"]):
            what = "stable" if st else "unstable"
            ax.plot(x[a:b + 1], y[a:b + 1], "-" if st else "--", color="k", lw=1.6 if st else 1.1,
                    label=None if what in drawn else what)
            drawn.add(what)
        for kind, g in bifurcations.groupby("kind", sort=False) if len(bifurcations) else ():
            marker, colour = MARKERS.get(kind, ("x", "k"))
            ok = g["confirmed"].astype(str).str.lower().eq("true")
            if ok.any():
                ax.plot(g["value"][ok], g[col][ok], marker, color=colour, ms=7, ls="none",
                        label=f"{kind.replace('_', ' ')} (confirmed)")
            if (~ok).any():
                ax.plot(g["value"][~ok], g[col][~ok], marker, mfc="none", color=colour, ms=7, ls="none",
                        label=f"{kind.replace('_', ' ')} (not confirmed or no change of stability)")
        ax.set_ylabel(label)
        if log:
            ax.set_xscale("log")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="best")
    axes[1].set_xlabel(name)
    if title:
        axes[0].set_title(title, fontsize=9)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    return fig


REGION_COLOURS = {"1": "tab:red", "2": "tab:gray", "3": "tab:green", "4": "tab:blue"}
"""The map's regions, coloured as ``studies.plots.sweep`` colours them."""
SPECIAL_MARKERS = {"cusp": "P", "resonance_1_1": "*", "resonance_1_2": "*", "resonance_1_3": "X",
                   "resonance_1_4": "X"}


def plot_curves(cells: pd.DataFrame, curves: pd.DataFrame, boundaries: pd.DataFrame, path, title: str = ""):
    """The bifurcation curves over the Figure 4 map's regions, in (k_d, k_r).

    Parameters
    ----------
    cells : DataFrame
        The map (``k_r``, ``k_d``, ``region``: 1-4 or blank for a failed case).
    curves : DataFrame
        ``curves.csv``'s rows (``curve``, ``kind``, ``k_d``, ``k_r``, ``label``, ``n_unstable_other``):
        each curve solid where the bifurcation is a loss of stability of an otherwise stable
        orbit (``n_unstable_other == 0``), dashed where the orbit is unstable anyway; its start
        and special points marked.
    boundaries : DataFrame
        ``boundaries.csv``'s rows: a tick between the two cells of each, coloured by the curve
        that passes between them, black where none does.

    Returns
    -------
    matplotlib.figure.Figure
        The saved figure.
    """
    from studies.continuation import region_label  # the one place a map cell's region is read

    fig = Figure(figsize=(9, 6))
    ax = fig.subplots()
    labels = cells["region"].map(region_label)
    for reg, colour in REGION_COLOURS.items():
        sub = cells[labels == reg]
        if len(sub):
            ax.scatter(sub.k_d, sub.k_r, marker="s", s=14, color=colour, alpha=0.45, lw=0, label=f"region {reg}")
    failed = cells[labels == "none"]
    if len(failed):
        ax.scatter(failed.k_d, failed.k_r, marker="x", s=10, color="0.3", lw=0.7, label="failed case")
    for direction, marker in (("k_d", "|"), ("k_r", "_")):
        sub = boundaries[boundaries.direction == direction] if len(boundaries) else boundaries
        for explained, g in (sub.groupby(sub.boundary == "bifurcation") if len(sub) else ()):
            colour = [MARKERS.get(k.split(";")[0], ("x", "k"))[1] if explained else "0.25" for k in g.kinds.fillna("")]
            ax.scatter((g.k_d_a + g.k_d_b) / 2, (g.k_r_a + g.k_r_b) / 2, marker=marker, s=70 if explained else 40,
                       c=colour, lw=1.6 if explained else 0.8, zorder=3)
    drawn = set()
    for cid, g in curves.groupby("curve", sort=True) if len(curves) else ():
        kind = g.kind.iloc[0]
        colour = MARKERS.get(kind, ("x", "k"))[1]
        x, y = g.k_d.to_numpy(float), g.k_r.to_numpy(float)
        for a, b, stable in stability_runs(g.n_unstable_other.to_numpy(int) == 0):
            key = (kind, stable)
            ax.plot(x[a:b + 1], y[a:b + 1], "-" if stable else "--", color=colour, lw=2.0 if stable else 1.2, zorder=4,
                    label=None if key in drawn else f"{kind.replace('_', ' ')} curve"
                                                     f"{' (loss of stability)' if stable else ' (orbit unstable)'}")
            drawn.add(key)
        start = g[g.label == "start"]
        ax.plot(start.k_d, start.k_r, MARKERS.get(kind, ("x", "k"))[0], color=colour, mec="k", ms=8, zorder=5)
        if len(start):
            ax.annotate(str(cid), (start.k_d.iloc[0], start.k_r.iloc[0]), xytext=(5, 5), textcoords="offset points",
                        fontsize=8, zorder=6)
        for label, h in g[g.label.isin(list(SPECIAL_MARKERS))].groupby("label"):
            ax.plot(h.k_d, h.k_r, SPECIAL_MARKERS[label], color="k", ms=9, ls="none", zorder=6,
                    label=None if label in drawn else label.replace("resonance_", "resonance ").replace("_", ":"))
            drawn.add(label)
    ax.plot([], [], "|", color="0.25", ms=8, ls="none", label="region boundary no computed curve explains")
    ax.plot([], [], "|", color="k", ms=9, mew=1.6, ls="none", label="region boundary a curve crosses (its colour)")
    ax.set_xlabel("deviation stiffness k_d")
    ax.set_ylabel("rotation stiffness k_r")
    if len(cells):
        pad_x = 0.02 * max(np.ptp(cells.k_d.to_numpy(float)), 1.0)
        pad_y = 0.04 * max(np.ptp(cells.k_r.to_numpy(float)), 1.0)
        ax.set_xlim(cells.k_d.min() - pad_x, cells.k_d.max() + pad_x)
        ax.set_ylim(cells.k_r.min() - pad_y, cells.k_r.max() + pad_y)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=3)
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    return fig
