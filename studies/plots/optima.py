"""The optima followed in C_in (``studies.category --strategy continuation``): PL and k_d of every branch.

:func:`figure_branches` draws ``branches.csv`` (``studies.category.branches_frame``) and the branches'
crossings (``ocp.continuation.optima.Crossing``), writes one PNG through
``studies.atomic.save_figure`` and returns the figure (object API, no backend).
"""
from __future__ import annotations

from pathlib import Path

import matplotlib
import matplotlib.ticker as mticker
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from studies.atomic import save_figure
from studies.measurements import as_flag
from studies.plots import LOG_RATIO


def _flag(values) -> np.ndarray:
    """A boolean column, also when read back from a CSV as text (unknown reads as False)."""
    return np.asarray([as_flag(v) is True for v in values], bool)


def figure_branches(frame: pd.DataFrame, crossings, path: Path, min_lift: float = 1.0, title: str = ""):
    """PL (left) and k_d (right; log when it spans more than a decade) against C_in for every branch of ``frame``.

    One colour per branch, its points joined in C_in; filled markers are verified optima, open
    ones KKT points the checks turned down (followed past them); a ring marks each study row
    (``selected``), a grey band each C_in interval where a branch's verification changes, an
    ``x`` with its C_in each crossing of two branches' PL (dashed when it involves unverified
    points). Returns the saved figure.
    """
    names = list(dict.fromkeys(frame["branch"]))
    cmap = matplotlib.colormaps["tab10"]
    colour = {n: cmap(i % 10) for i, n in enumerate(names)}
    fig = Figure(figsize=(11, 4.6), constrained_layout=True)
    ax_pl, ax_kd = fig.subplots(1, 2)
    for n in names:
        g = frame[frame["branch"] == n].sort_values("C_in")
        c, ok, sel = g["C_in"].to_numpy(float), _flag(g["verified"]), _flag(g["selected"])
        col = colour[n]
        for ax, q in ((ax_pl, "PL"), (ax_kd, "k_d")):
            y = g[q].to_numpy(float)
            ax.plot(c, y, "-", color=col, lw=1.2)
            ax.plot(c[ok], y[ok], "o", color=col, ms=5)
            ax.plot(c[~ok], y[~ok], "o", mfc="none", color=col, ms=5)
            ax.plot(c[sel], y[sel], "o", mfc="none", mec="k", ms=11, mew=1.2)
        # where the followed KKT point stops (or starts) passing the checks
        for (c0, v0), (c1, v1) in zip(zip(c, ok), zip(c[1:], ok[1:])):
            if v0 != v1:
                for ax in (ax_pl, ax_kd):
                    ax.axvspan(c0, c1, color="grey", alpha=0.18, lw=0)
    for x in crossings:
        ax_pl.plot([x.C_in], [x.PL], "x", color="k", ms=11, mew=2)
        ax_pl.axvline(x.C_in, color="k", lw=0.8, ls="-" if x.verified else "--")
        ax_pl.annotate(f"cross C_in = {x.C_in:.4g}", (x.C_in, x.PL), textcoords="offset points", xytext=(6, 8),
                       fontsize=8)
    ax_pl.set_ylabel("PL [s/m]")
    kd = frame["k_d"].to_numpy(float)
    kd = kd[np.isfinite(kd) & (kd > 0)]
    if kd.size and kd.max() > LOG_RATIO * kd.min():  # rival basins decades apart in k_d
        ax_kd.set_yscale("log")
        ax_kd.set_ylabel("k_d [-] (log)")
    else:
        ax_kd.yaxis.set_major_formatter(mticker.ScalarFormatter(useOffset=False))
        ax_kd.set_ylabel("k_d [-]")
    for ax in (ax_pl, ax_kd):
        ax.set_xlabel("C_in [-]")
        ax.grid(alpha=0.3, which="both")
    handles = [Line2D([], [], color=colour[n], lw=2, label=f"branch {n}") for n in names]
    handles += [Line2D([], [], color="grey", ls="", marker="o", label="verified optimum"),
                Line2D([], [], color="grey", ls="", marker="o", mfc="none", label="turned down by the checks"),
                Line2D([], [], color="k", ls="", marker="o", mfc="none", ms=11, label="the study's row"),
                Line2D([], [], color="grey", lw=6, alpha=0.3, label="verification changes"),
                Line2D([], [], color="k", ls="", marker="x", mew=2, label="PL crossing")]
    fig.legend(handles=handles, loc="outside right center", fontsize=8)
    crossing_text = ("no PL crossing where both are followed" if len(names) > 1 and not len(crossings) else
                     ", ".join(f"crossing at C_in = {x.C_in:.4g}" for x in crossings))
    fig.suptitle((title + ": " if title else "") + f"max PL s.t. L >= {min_lift:g}"
                 + (f"; {crossing_text}" if crossing_text else ""), fontsize=10)
    save_figure(fig, path, dpi=130)
    return fig
