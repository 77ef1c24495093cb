"""The bifurcation diagram of ``studies.continuation``: L and PL of the periodic wingbeats along a branch.

Drawn from the rows of ``branch.csv`` and ``bifurcations.csv`` already computed, with
matplotlib's object API (``Figure()``), written through ``studies.atomic.save_figure``.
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
