"""Figure 4 of the stiffness sweep (``studies.sweep``): L and PL over (k_d, k_r), the regions, the cases.

:func:`figure` draws the map already computed, writes it as a PNG through
``studies.atomic.save_figure`` and returns the ``matplotlib.figure.Figure`` (object API: no
backend, nothing left open).
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from studies.atomic import save_figure


def figure(df: pd.DataFrame, reps: pd.DataFrame, shares: pd.DataFrame, path):
    """Figure 4: contours of L (a) and PL (b) over (k_d, k_r), cubic interpolation.

    Parameters
    ----------
    df : pandas.DataFrame
        The map, ``ocp.parallel.grid.COLUMNS`` (one row per case).
    reps : pandas.DataFrame
        :func:`representative`'s cases (``case``, ``k_d``, ``k_r``): a starred, labelled marker each,
        fully inside both panels.
    shares : pandas.DataFrame
        ``region`` and ``share`` of every region (the legend's percentages).
    path : Path
        The PNG written.

    Returns
    -------
    matplotlib.figure.Figure
        The saved figure; the legend (panel b) names every series of both panels.
    """
    # imported here, not with the module: every spawned sweep worker re-imports studies.sweep
    # (``python -m``'s main module) and none of them draws
    from matplotlib import patheffects
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from scipy.interpolate import griddata

    halo_pt, star_size = 3.0, 200.0  # white halo [pt] around dark labels and lines; star area [pt^2]
    halo = [patheffects.withStroke(linewidth=halo_pt, foreground="w")]
    # the L = 1 line: black in a white halo, visible on the dark and the light map alike
    l1_style = dict(color="k", lw=1.8, path_effects=[patheffects.withStroke(linewidth=1.8 + halo_pt, foreground="w")])
    ok = df[df.status == "ok"]
    fig = Figure(figsize=(13, 5))
    axes = fig.subplots(1, 2, sharey=True)
    colors = {1: "tab:red", 2: "tab:gray", 3: "tab:green", 4: "tab:blue"}
    can_contour = len(ok) >= 4 and ok.k_d.nunique() >= 2 and ok.k_r.nunique() >= 2
    extra = []  # legend entries drawn on one panel only: (handle, label)
    for ax, col, title in ((axes[0], "L", "(a) lift-to-weight ratio L"), (axes[1], "PL", "(b) mean power loading PL [s/m]")):
        if can_contour:
            kd = np.linspace(ok.k_d.min(), ok.k_d.max(), 300)
            kr = np.linspace(ok.k_r.min(), ok.k_r.max(), 150)
            KD, KR = np.meshgrid(kd, kr)
            # scaled axes: k_d spans ~100x the range of k_r, cubic interpolation needs comparable scales
            sx, sy = ok.k_d.max() - ok.k_d.min(), ok.k_r.max() - ok.k_r.min()
            Z = griddata((ok.k_d / sx, ok.k_r / sy), ok[col], (KD / sx, KR / sy), method="cubic")
            cs = ax.contourf(KD, KR, Z, levels=20, cmap="viridis")
            fig.colorbar(cs, ax=ax, label=col)
            if col == "L":
                if ok.L.min() <= 1 <= ok.L.max():
                    ax.contour(KD, KR, Z, levels=[1.0], colors=l1_style["color"], linewidths=l1_style["lw"],
                               zorder=3).set_path_effects(l1_style["path_effects"])
                    extra.append((Line2D([], [], **l1_style), "L = 1 (panel a)"))
                else:
                    ax.text(0.98, 0.98, f"L = 1 contour absent: L in [{ok.L.min():.3g}, {ok.L.max():.3g}]",
                            transform=ax.transAxes, color="w", fontsize=9, ha="right", va="top",
                            bbox=dict(facecolor="k", alpha=0.5, lw=0))
        else:
            sc = ax.scatter(ok.k_d, ok.k_r, c=ok[col], s=60, cmap="viridis")
            fig.colorbar(sc, ax=ax, label=col)
        for reg, color in colors.items():
            sub = df[df.region == reg]
            share = float(shares.loc[shares.region == reg, "share"].iloc[0])
            ax.scatter(sub.k_d, sub.k_r, s=6, color=color, alpha=0.8, label=f"region {reg} ({100 * share:.0f} %)")
        failed = df[df.status != "ok"]
        if len(failed):
            ax.scatter(failed.k_d, failed.k_r, marker="x", color="k", label="failed")
        ax.scatter(reps.k_d, reps.k_r, marker="*", s=star_size, color="w", edgecolors="k", zorder=5)
        # dark text in a white halo: readable on the map and on the blank outside its hull alike
        for _, r in reps.iterrows():
            ax.annotate(r["case"], (r["k_d"], r["k_r"]), xytext=(6, 4), textcoords="offset points",
                        color="k", fontweight="bold", zorder=6, path_effects=halo)
        ax.set_xlabel("deviation stiffness k_d")
        ax.set_title(title)
    axes[0].set_ylabel("rotation stiffness k_r")
    # the contour's sticky edges pin the view to the grid's edge rows, cutting a star there in
    # half (R2, k_r = 14): every case and every star gets a margin of 6 % of the span
    pts = np.r_[df[["k_d", "k_r"]].to_numpy(float), reps[["k_d", "k_r"]].to_numpy(float)]
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts):
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        pad = 0.06 * np.where(hi > lo, hi - lo, np.maximum(np.abs(hi), 1.0))
        for ax in axes:
            (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
            ax.set_xlim(min(x0, lo[0] - pad[0]), max(x1, hi[0] + pad[0]))
            ax.set_ylim(min(y0, lo[1] - pad[1]), max(y1, hi[1] + pad[1]))
    handles, labels = axes[1].get_legend_handles_labels()
    for h, lab in extra:
        handles.append(h)
        labels.append(lab)
    # below the panel, not on it: in its corner it hid the map's best cases (high k_r, high k_d)
    axes[1].legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=4, fontsize=8,
                   framealpha=0.8)
    fig.suptitle("Figure 4 (ours): k_s = {:g}, C_in = {:g}; regions by studies.regions.REGION_RULE".format(
        df.k_s.iloc[0], df.C_in.iloc[0]), fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
    return fig
