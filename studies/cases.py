"""Table II: the four representative cases R1-R4, simulated from rest, beside the paper.

``python -m studies.cases [--out DIR] [--quick] [--integrator {cvodes,idas}] [--reading NAME]
[--set NAME=VALUE ...] [--insect NAME]`` integrates R1-R4 (k_s = 33.92, C_in = 21) for 40
wingbeats from rest with one Simulator of the model those choose (default: the paper-implied
reading, the fruit fly; another insect runs Table II's fruit-fly coefficients) and writes

- ``table_ii.csv``: L and PL of the last 10 wingbeats, kinematics, status, the paper's L and
  PL, the differences and the power balance of the averaged wingbeats;
- ``kinematics_vs_paper.csv``: the kinematics the paper's text quotes for R3 and R1, ours
  beside theirs;
- ``fig5_angles.png`` (stroke, rotation, deviation over the last wingbeat), ``fig6_chords.png``
  (chord cross-sections every 0.025 wingbeat), ``tip_paths.png``, ``lift.png``;
- ``run.json``.

A case whose integration fails is reported in its row and left out of the figures.
"""
from __future__ import annotations

import math
import textwrap
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from dynamics import Model, ModelSpec, build_model
from dynamics.equations import PARAM_NAMES
from dynamics.geometry import chord_snapshots, tip_path
from ocp import ShootingOptions, SimulationResult, Simulator
from ocp.analysis import Analysis
from ocp.interrupt import deferred_interrupt
from ocp.status import Outcome, Status
from ocp.simulate.shooting import INTEGRATORS

from . import paper
from ._common import (analysis_from_args, make_parser, prepare_out, run_main, save_figure, write_csv,
                      spec_from_args, write_run_record)

STUDY = "cases"
COLUMNS = ["case", "C_in", "k_s", "k_r", "k_d", "L", "PL", "L_paper", "PL_paper",
           "stroke_amp_deg", "rotation_amp_deg", "deviation_min_deg", "deviation_max_deg", "status",
           "L_diff", "L_ratio", "PL_diff", "PL_ratio", "power_balance"]
KINEMATICS_COLUMNS = ["case", "quantity", "relation", "ours", "paper", "difference", "claim_holds"]
SNAPSHOT_STEP = 0.025
"""Spacing of the chord snapshots of Figure 6 [wingbeats] (the paper's 0.025/1)."""
FIGURES = ("fig5_angles.png", "fig6_chords.png", "tip_paths.png", "lift.png")
DOWN, UP = "tab:blue", "tab:red"
CASE_COLOURS = {"R1": "tab:orange", "R2": "tab:green", "R3": "tab:blue", "R4": "tab:purple"}


def shooting_options(quick: bool, integrator: str = "cvodes", analysis: Analysis | None = None) -> ShootingOptions:
    """The paper's 40 wingbeats, last 10 averaged; ``quick``: 6 wingbeats, last 2 averaged."""
    analysis = analysis or Analysis()
    if quick:
        return ShootingOptions(integrator=integrator, n_wingbeats=6, n_average=2, samples_per_wingbeat=40,
                               analysis=analysis)
    return ShootingOptions(integrator=integrator, n_wingbeats=40, n_average=10, samples_per_wingbeat=200,
                           analysis=analysis)


@dataclass
class CaseRun:
    """One case: its name, coefficients and the simulation (None if it could not start)."""

    name: str
    params: dict
    result: SimulationResult | None
    status: str

    @property
    def success(self) -> bool:
        return self.result is not None and self.result.success


def run_cases(simulator: Simulator, cases: pd.DataFrame) -> list[CaseRun]:
    """Simulate every row of ``cases`` (indexed by case, columns k_s, k_r, k_d, C_in).

    A case the simulator rejects or fails is kept with its status; the others go on.
    """
    runs = []
    for name, row in cases.iterrows():
        params = {k: float(row[k]) for k in PARAM_NAMES}
        try:
            res = simulator.run(**params)
        except (ValueError, RuntimeError) as err:
            runs.append(CaseRun(str(name), params, None, f"failed: {err}"))
            continue
        runs.append(CaseRun(str(name), params, res, res.status))
    return runs


def table_ii(runs: list[CaseRun], paper_table: pd.DataFrame) -> pd.DataFrame:
    """Our Table II beside the paper's, with differences (ours - paper) and ratios (ours / paper).

    ``power_balance`` is (mean input + mean aerodynamic power) / mean input power over the
    averaged wingbeats: zero on a periodic cycle, so it says whether the transient has died.
    """
    rows = []
    for run in runs:
        res = run.result if run.success else None
        L = res.L if res else math.nan
        PL = res.PL if res else math.nan
        L_p, PL_p = float(paper_table.loc[run.name, "L"]), float(paper_table.loc[run.name, "PL"])
        # on a periodic cycle the input work is all dissipated by the air: ~0 once transients die
        power_balance = (res.mean_power + res.mean_aero_power) / res.mean_power if res else math.nan
        angles = {f"{a}_deg": math.degrees(getattr(res, a)) if res else math.nan
                  for a in ("stroke_amp", "rotation_amp", "deviation_min", "deviation_max")}
        rows.append(dict(case=run.name, **run.params, L=L, PL=PL, L_paper=L_p, PL_paper=PL_p, **angles,
                         status=run.status, L_diff=L - L_p, L_ratio=L / L_p, PL_diff=PL - PL_p,
                         PL_ratio=PL / PL_p, power_balance=power_balance))
    return pd.DataFrame(rows, columns=COLUMNS)


def kinematics_vs_paper(table: pd.DataFrame) -> pd.DataFrame:
    """The kinematics quoted in the paper's Section III (R3 values, R1 bounds), ours beside them."""
    by_case = table.set_index("case")
    r3, r1 = paper.R3_KINEMATICS, paper.R1_KINEMATICS
    claims = [("R3", "stroke_amp_deg", "=", r3["stroke_amp_deg"]),
              ("R3", "rotation_amp_deg", "=", r3["rotation_amp_deg"]),
              ("R3", "deviation_max_deg", "=", r3["deviation_max_deg"]),
              ("R1", "rotation_amp_deg", ">", r1["rotation_amp_deg_above"]),
              ("R1", "deviation_min_deg", "=", r1["deviation_min_deg"]),
              ("R1", "deviation_max_deg", "=", r1["deviation_max_deg"])]
    rows = []
    for case, quantity, relation, value in claims:
        ours = float(by_case.loc[case, quantity]) if case in by_case.index else math.nan
        if relation == ">" and math.isfinite(ours):
            holds = "yes" if ours > value else "no"
        else:
            holds = ""  # a quoted value, not a bound: judged by the difference
        rows.append(dict(case=case, quantity=quantity, relation=relation, ours=ours, paper=value,
                         difference=ours - value, claim_holds=holds))
    return pd.DataFrame(rows, columns=KINEMATICS_COLUMNS)


# --- figures ------------------------------------------------------------------------------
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
    """Figure 5: phi, psi, theta [deg] over the last wingbeat, four cases; returns the (closed) figure.

    A failed case is named in the legend and, with its reason, under the title; it draws no line.
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(7.5, 8.5), sharex=True, constrained_layout=True)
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
    plt.close(fig)
    return fig


def figure_chords(runs, model, options, path: Path, r_hat: float):
    """Figure 6: chord cross-sections every 0.025 wingbeat; rows full / down / up, columns cases.

    The rows are named on the first column that draws a case; a failed case's column is one
    narrower panel titled ``"<case>: failed"`` with its reason once. Returns the (closed) figure.
    """
    import matplotlib.pyplot as plt

    idx = _snapshot_indices(options)
    widths = [1.0 if run.success else 0.6 for run in runs]  # a failed case needs a message, not a panel
    fig, axes = plt.subplots(3, len(runs), figsize=(3.4 * sum(widths), 8.0), squeeze=False,
                             constrained_layout=True, gridspec_kw={"width_ratios": widths})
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
        down = idx < options.samples_per_wingbeat // 2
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
    plt.close(fig)
    return fig


def figure_tip_paths(runs, model, options, path: Path):
    """Wing-tip path over the last wingbeat, seen from the side (body X forward, Z up); returns the
    (closed) figure, a failed case's panel holding only its reason."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(runs), figsize=(3.6 * len(runs), 4.0), squeeze=False,
                             sharey=True, layout="constrained")
    R = model.morphology.R * 1e3
    for ax, run in zip(axes[0], runs):
        ax.set_title(run.name)
        if not run.success:
            _mark_failed(ax, run)
            continue
        phase, x = _last_cycle(run.result, options.n_wingbeats)
        tip = tip_path(x, model) * 1e3
        down = phase < 0.5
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
    plt.close(fig)
    return fig


def figure_lift(runs, simulator: Simulator, table: pd.DataFrame, options, path: Path):
    """Lift of both wings over weight through the last wingbeat, with our and the paper's mean; returns
    the (closed) figure, a failed case's panel holding only its reason."""
    import matplotlib.pyplot as plt

    model, wings = simulator.model, simulator.options.analysis.lift_wings
    scale = wings / model.morphology.weight
    fig, axes = plt.subplots(1, len(runs), figsize=(3.6 * len(runs), 3.8), squeeze=False,
                             sharey=True, layout="constrained")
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
    plt.close(fig)
    return fig


# --- the study ----------------------------------------------------------------------------
def run_study(out: Path, options: ShootingOptions, cases: pd.DataFrame | None = None,
              r_hat: float | None = None, started: float | None = None, model: Model | None = None) -> pd.DataFrame:
    """Simulate ``cases`` (default: the paper's Table II), write the CSVs, figures and run.json.

    ``model`` defaults to ``build_model()`` (the paper-implied reading, the fruit fly); its
    spec (conventions, insect, morphology) is recorded in run.json. Returns our Table II
    (:data:`COLUMNS`).
    """
    started = time.perf_counter() if started is None else started
    paper_table = paper.table_ii()
    cases = paper_table if cases is None else cases
    model = model or build_model()
    r_hat = model.morphology.r2_hat if r_hat is None else r_hat
    simulator = Simulator(model, options)
    runs = run_cases(simulator, cases)
    table = table_ii(runs, paper_table)
    kin = kinematics_vs_paper(table)
    out.mkdir(parents=True, exist_ok=True)
    # every file of this run, or (a Ctrl-C before this block) none of them
    with deferred_interrupt():
        write_csv(table, out / "table_ii.csv", index=False)
        write_csv(kin, out / "kinematics_vs_paper.csv", index=False)
        figure_angles(runs, options, out / FIGURES[0])
        figure_chords(runs, model, options, out / FIGURES[1], r_hat)
        figure_tip_paths(runs, model, options, out / FIGURES[2])
        figure_lift(runs, simulator, table, options, out / FIGURES[3])
        write_run_record(out, STUDY, spec=ModelSpec.of(model), analysis=options.analysis, solver_options=options.as_dict(),
                         started=started, extra=dict(
                             paper_source=paper.SOURCE,
                             cases={r.name: dict(**r.params, status=r.status) for r in runs},
                             figure_span_station_r_hat=r_hat, snapshot_step_wingbeats=SNAPSHOT_STEP,
                             files=["table_ii.csv", "kinematics_vs_paper.csv", *FIGURES]))
    return table


def _number(v) -> str:
    """A console cell: 4 significant digits, ``"-"`` where there is no number (a failed case's;
    the CSVs keep NaN, it is data)."""
    return "-" if pd.isna(v) else f"{v:.4g}"


def _print_tables(table: pd.DataFrame, kin: pd.DataFrame):
    fmt = {c: _number for c in table.columns if c not in ("case", "status")}
    print("Table II, ours beside the paper (L: lift/weight, PL: power loading [s/m]; diff = ours - paper;"
          " -: no number, the case failed)")
    print(table.to_string(index=False, formatters=fmt, na_rep="-"))
    print()
    print("Kinematics quoted in the paper's Section III [deg]")
    print(kin.to_string(index=False, formatters={c: _number for c in ("ours", "paper", "difference")},
                        na_rep="-"))


def main(argv=None) -> int:
    """Command line: ``python -m studies.cases [--out DIR] [--quick] [--integrator NAME] [--reading NAME]
    [--set NAME=VALUE ...] [--insect NAME]``."""
    started = time.perf_counter()
    parser = make_parser(STUDY, "Table II cases R1-R4 from rest, beside the paper")
    parser.add_argument("--integrator", choices=INTEGRATORS, default="cvodes",
                        help="SUNDIALS integrator (default cvodes; idas integrates the DAE form)")
    args = parser.parse_args(argv)
    spec = spec_from_args(parser, args)
    analysis = analysis_from_args(parser, args)
    options = shooting_options(args.quick, args.integrator, analysis)
    prepare_out(parser, args, STUDY, spec, {"shooting": options.as_dict()}, analysis)
    table = run_study(args.out, options, started=started, model=spec.build())
    _print_tables(table, kinematics_vs_paper(table))
    print(f"\nwrote {args.out}/table_ii.csv, kinematics_vs_paper.csv, {', '.join(FIGURES)}, run.json")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_main(main))
