"""Figures 5 and 6, the wing-tip paths and the lift of the Table II cases (``studies.cases``).

Each function draws one figure from the cases already simulated (``studies.cases.CaseRun``,
a failed case named with its reason rather than drawn), writes it as a PNG through
``studies.atomic.save_figure`` and returns the ``matplotlib.figure.Figure`` (object API:
no backend, nothing left open).
"""
from __future__ import annotations

import textwrap
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from dynamics.geometry import chord_snapshots, tip_path
from ocp import ShootingOptions, SimulationResult, Simulator
from ocp.status import Outcome, Status
from studies import paper
from studies.atomic import save_figure
from studies.plots import DOWN, SNAPSHOT_STEP, UP, downstroke

if TYPE_CHECKING:  # only named in annotations: studies.cases imports this module
    from studies.cases import CaseRun

CASE_COLOURS = {"R1": "tab:orange", "R2": "tab:green", "R3": "tab:blue", "R4": "tab:purple"}
"""Figure 5: the colour of each case."""


def _last_cycle(res: SimulationResult, n_wingbeats: int):
    """Phase in [0, 1] and states of the last wingbeat."""
    t, x = res.last_cycles(1)
    return t - (n_wingbeats - 1), x


def _snapshot_indices(options: ShootingOptions) -> np.ndarray:
    """Grid indices, within the last wingbeat, of the snapshots 0, 0.025, ..., 0.975."""
    stride = options.samples_per_wingbeat * SNAPSHOT_STEP
    if abs(stride - round(stride)) > 1e-9 or round(stride) < 1:
        raise ValueError(f"samples_per_wingbeat must be a multiple of {round(1 / SNAPSHOT_STEP)} "
                         f"for snapshots every {SNAPSHOT_STEP} wingbeat, got {options.samples_per_wingbeat}")
    return np.arange(0, options.samples_per_wingbeat, int(round(stride)))


def _failure(run: CaseRun) -> str:
    """Why ``run`` failed, for a reader: its status without the leading ``"failed: "``."""
    outcome = Outcome.parse(run.status)
    return outcome.reason if outcome is not None and outcome.status is Status.FAILED and outcome.reason else run.status


def _mark_failed(ax, run: CaseRun, title: str | None = None, top: bool = False, **title_kw):
    """A failed case's panel: the title ``"<case>: failed"`` (or ``title``), the reason once,
    centred (``top``: right under the title), no axes (an empty 0..1 frame would read as data)."""
    ax.set_title(title or f"{run.name}: failed", **title_kw)
    ax.text(0.5, 0.99 if top else 0.5, textwrap.fill(_failure(run), 28), transform=ax.transAxes, ha="center",
            va="top" if top else "center",
            fontsize=9, color="0.25", bbox=dict(boxstyle="round", facecolor="0.95", edgecolor="0.6"))
    ax.set_axis_off()


def _label_first_drawn(axes, runs, ylabel: str):
    """Put ``ylabel`` and the y tick labels on the first panel of ``axes`` that holds a case's data.

    With shared y axes only the first panel carries them; when that case failed (its axes
    off) they would vanish with it.
    """
    first = next((ax for ax, run in zip(axes, runs) if run.success), None)
    if first is not None:
        first.set_ylabel(ylabel)
        first.yaxis.set_tick_params(labelleft=True)


def _stroke_halves(ax):
    ax.axvline(0.5, color="0.6", lw=0.8, ls="--")
    ax.text(0.25, 1.01, "downstroke", transform=ax.transAxes, ha="center", va="bottom", fontsize=8)
    ax.text(0.75, 1.01, "upstroke", transform=ax.transAxes, ha="center", va="bottom", fontsize=8)


def _figure_legend(fig, axes):
    """One legend below the figure, from the first panel that drew something."""
    handles, labels = next((a.get_legend_handles_labels() for a in axes if a.lines), ([], []))
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncol=len(handles), fontsize=8)


def figure_angles(runs, options, path: Path):
    """Figure 5: phi, psi, theta [deg] over the last wingbeat, four cases; returns the saved figure.

    A failed case is named in the legend and, with its reason, under the title; it draws no line.
    """
    fig = Figure(figsize=(7.5, 8.5), constrained_layout=True)
    axes = fig.subplots(3, 1, sharex=True)
    panels = (("stroke angle $\\phi$ [deg]", 0, "stroke_amp_deg"),
              ("rotation angle $\\psi$ [deg]", 2, "rotation_amp_deg"),
              ("deviation angle $\\theta$ [deg]", 1, "deviation_max_deg"))
    for ax, (label, i, key) in zip(axes, panels):
        for run in runs:
            if not run.success:
                ax.plot([], [], color=CASE_COLOURS.get(run.name), label=f"{run.name} (failed, not drawn)")
                continue
            phase, x = _last_cycle(run.result, options.n_wingbeats)
            ax.plot(phase, np.degrees(x[i]), color=CASE_COLOURS.get(run.name), lw=1.6, label=run.name)
        ref = paper.R3_KINEMATICS[key]
        levels = (ref,) if key == "deviation_max_deg" else (ref, -ref)
        for k, v in enumerate(levels):
            ax.axhline(v, color=CASE_COLOURS["R3"], lw=0.8, ls=":",
                       label="paper R3 (amplitude / max)" if k == 0 else None)
        ax.axhline(0, color="0.8", lw=0.6)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        _stroke_halves(ax)
    axes[0].legend(ncol=5, fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.06))
    failed = "".join(f"\n{run.name} failed (not drawn): {_failure(run)}" for run in runs if not run.success)
    fig.suptitle(f"Figure 5: wing angles over wingbeat {options.n_wingbeats}{failed}", fontsize=10)
    axes[-1].set_xlabel(f"stroke cycle (wingbeat {options.n_wingbeats})")
    axes[-1].set_xlim(0, 1)
    save_figure(fig, path, dpi=130)
    return fig


def figure_chords(runs, model, options, path: Path, r_hat: float):
    """Figure 6: chord cross-sections every 0.025 wingbeat; rows full / down / up, columns cases.

    The rows are named on the first column that draws a case; a failed case's column is one
    narrower panel titled ``"<case>: failed"`` with its reason once. Returns the saved figure.
    """
    idx = _snapshot_indices(options)
    widths = [1.0 if run.success else 0.6 for run in runs]  # a failed case needs a message, not a panel
    fig = Figure(figsize=(3.4 * sum(widths), 8.0), constrained_layout=True)
    axes = fig.subplots(3, len(runs), squeeze=False, gridspec_kw={"width_ratios": widths})
    row_names = ("full wingbeat", "downstroke", "upstroke")
    first_drawn = None
    for j, run in enumerate(runs):
        col = axes[:, j]
        col[0].set_title(run.name)
        if not run.success:
            # one panel spanning the column: the failure said once, beside its title
            grid = col[0].get_subplotspec().get_gridspec()
            for ax in col:
                ax.remove()
            _mark_failed(fig.add_subplot(grid[:, j]), run, top=True)
            continue
        first_drawn = j if first_drawn is None else first_drawn
        _, x = _last_cycle(run.result, options.n_wingbeats)
        snap = chord_snapshots(x[:, idx], model, r_hat)
        le, te = snap.leading_edge * 1e3, snap.trailing_edge * 1e3  # mm
        down = downstroke(idx / options.samples_per_wingbeat)
        for ax, which in zip(col, (np.ones_like(down), down, ~down)):
            for k in np.flatnonzero(which):
                colour = DOWN if down[k] else UP
                ax.plot([le[0, k], te[0, k]], [le[1, k], te[1, k]], color=colour, lw=1.0)
                ax.plot(le[0, k], le[1, k], "o", color=colour, ms=3)
        pts = np.hstack([le, te])
        pad = 0.1 * snap.chord * 1e3
        for ax in col:
            ax.set_xlim(pts[0].min() - pad, pts[0].max() + pad)
            ax.set_ylim(pts[1].min() - pad, pts[1].max() + pad)
            ax.set_aspect("equal", adjustable="box")
            ax.grid(alpha=0.3)
        col[-1].set_xlabel(f"stroke arc $r\\phi$ at r = {snap.r * 1e3:.2f} mm [mm]")
    if first_drawn is not None:
        for i, name in enumerate(row_names):
            axes[i, first_drawn].set_ylabel(f"{name}\nvertical Z [mm]")
    fig.suptitle(f"Chord cross-sections every {SNAPSHOT_STEP} wingbeat over wingbeat {options.n_wingbeats} "
                 f"(dot: leading edge; blue: downstroke, red: upstroke)", fontsize=10)
    save_figure(fig, path, dpi=130)
    return fig


def figure_tip_paths(runs, model, options, path: Path):
    """Wing-tip path over the last wingbeat, seen from the side (body X forward, Z up); returns the
    saved figure, a failed case's panel holding only its reason."""
    fig = Figure(figsize=(3.6 * len(runs), 4.0), layout="constrained")
    axes = fig.subplots(1, len(runs), squeeze=False, sharey=True)
    R = model.morphology.R * 1e3
    for ax, run in zip(axes[0], runs):
        ax.set_title(run.name)
        if not run.success:
            _mark_failed(ax, run)
            continue
        phase, x = _last_cycle(run.result, options.n_wingbeats)
        tip = tip_path(x, model) * 1e3
        down = downstroke(phase)
        ax.plot(tip[0, down], tip[2, down], color=DOWN, lw=1.6, label="downstroke")
        ax.plot(tip[0, ~down], tip[2, ~down], color=UP, lw=1.6, label="upstroke")
        ax.plot(tip[0, 0], tip[2, 0], "ko", ms=4, label="start of cycle")
        ax.set_xlim(-1.05 * R, 1.05 * R)
        ax.set_xlabel("tip X (forward) [mm]")
        ax.grid(alpha=0.3)
    _label_first_drawn(axes[0], runs, "tip Z (up) [mm]")
    _figure_legend(fig, axes[0])
    fig.suptitle(f"Wing-tip paths over wingbeat {options.n_wingbeats}, side view (wing length {R:.1f} mm)",
                 fontsize=10)
    save_figure(fig, path, dpi=130)
    return fig


def figure_lift(runs, simulator: Simulator, table: pd.DataFrame, options, path: Path):
    """Lift of both wings over weight through the last wingbeat, with our and the paper's mean; returns
    the saved figure, a failed case's panel holding only its reason."""
    model, wings = simulator.model, simulator.options.analysis.lift_wings
    scale = wings / model.morphology.weight
    fig = Figure(figsize=(3.6 * len(runs), 3.8), layout="constrained")
    axes = fig.subplots(1, len(runs), squeeze=False, sharey=True)
    by_case = table.set_index("case")
    for ax, run in zip(axes[0], runs):
        L, L_p = by_case.loc[run.name, "L"], by_case.loc[run.name, "L_paper"]
        if not run.success:
            _mark_failed(ax, run, f"{run.name}: failed (paper L = {L_p:.3g})", pad=14, fontsize=10)
            continue
        ax.set_title(f"{run.name}: L = {L:.3g} (paper {L_p:.3g})", pad=14, fontsize=10)
        res = run.result
        lift = simulator.dense_outputs(res)["lift"]
        mask = res.t >= res.t[-1] - 1 - 1e-9
        phase = res.t[mask] - (options.n_wingbeats - 1)
        ax.plot(phase, scale * lift[mask], color="k", lw=1.4, label="instantaneous")
        ax.axhline(L, color="tab:green", lw=1.2, label=f"our L (mean of last {options.n_average} wingbeats)")
        ax.axhline(L_p, color="tab:red", lw=1.2, ls="--", label="paper L (Table II)")
        ax.axhline(0, color="0.7", lw=0.6)
        ax.set_xlim(0, 1)
        ax.set_xlabel(f"stroke cycle (wingbeat {options.n_wingbeats})")
        ax.grid(alpha=0.3)
        _stroke_halves(ax)
    _figure_legend(fig, axes[0])
    _label_first_drawn(axes[0], runs, f"{wings} x lift / weight [-]")
    save_figure(fig, path, dpi=130)
    return fig
