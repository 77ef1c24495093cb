"""The periodic motions of Table II's R1-R4, found directly by collocation, beside the paper's
40-wingbeat transients: are they periodic, stable, and where do the transients land?

``python -m studies.limit_cycles [--out DIR] [--quick] [--reading NAME] [--set NAME=VALUE ...] [--insect NAME]`` writes
``limit_cycles.csv``, ``limit_cycles.png`` (each cycle beside its transient's last wingbeat), ``mesh_refinement.csv``
(R3; not with --quick) and ``run.json``.

Every reported cycle is meant to be periodic to ``REFINE_TOL`` (CVODES residual 1e-6): a collocation
cycle above it is re-solved at the same coefficients by CVODES single shooting warm-started from it
(:func:`ocp.periodic.problem.refine_by_shooting`; collocation converges at first order on the paper-implied
strokes). The shooting cycle is kept when it succeeded, meets the target and is the same orbit (L,
PL within 1 %); its Floquet multipliers are then its own. Otherwise the collocation cycle is kept
and ``refine_note`` says why; ``residual_ok`` says whether the reported cycle meets the target,
``mesh`` what found it, ``refined`` whether it is the shooting one.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pandas as pd

from matplotlib.figure import Figure

from dynamics import build_model
from dynamics.equations import PARAM_NAMES
from ocp.analysis import Analysis
from ocp.interrupt import deferred_interrupt
from ocp.periodic.collocation import Collocation
from ocp.periodic.problem import (REFINE_TOL, PeriodicProblem, SolverOptions, describe_transcription,
                                  mesh_refinement, refine_by_shooting, shooting_solver)
from ocp.simulate.shooting import ShootingOptions, Simulator
from studies import paper
from studies.atomic import save_figure, write_csv
from studies.cli import analysis_from_args, make_parser, run_main, spec_from_args
from studies.records import prepare_out, write_run_record

STUDY = "limit_cycles"
COLUMNS = ("case", "found", "L", "PL", "L_transient", "PL_transient", "periodicity_residual", "residual_ok",
           "max_floquet_modulus", "stable", "mesh", "refined", "refine_note", "solve_s", "status")
LAND_TOL = 5e-3
"""Relative L/PL agreement for "the transient lands on the cycle" (0.5 %)."""


def trajectory(solver, res, t) -> np.ndarray:
    """A result's own discrete solution at times ``t`` (mod 1): collocation polynomials or shooting nodes."""
    values = dict(res.variables, _p=np.array([res.params[n] for n in PARAM_NAMES]))
    return solver.disc.trajectory(values, t)


def find_cycles(cases: pd.DataFrame, mesh: Collocation, model=None, n_wingbeats: int = 40,
                refine_tol: float | None = None, analysis: Analysis | None = None):
    """Cycle and transient from rest for every case; returns (rows, curves, collocation solver).

    Parameters
    ----------
    cases : DataFrame
        Indexed by case, with k_s, k_r, k_d, C_in (and the paper's L, PL).
    mesh : Collocation
    model : dynamics.Model, optional
    n_wingbeats : int
        Wingbeats of the transient from rest; its last one is the collocation guess.
    refine_tol : float, optional
        CVODES periodicity residual [rad, rad/wb] above which a cycle is re-solved by single
        shooting (:func:`ocp.periodic.problem.refine_by_shooting`); None (default) reports the
        collocation cycles as solved. The study passes ``REFINE_TOL``.
    analysis : ocp.analysis.Analysis, optional
        How L and PL are measured (default ``Analysis()``).
    """
    model = model or build_model()
    analysis = analysis or Analysis()
    solver = PeriodicProblem(model, options=SolverOptions(), analysis=analysis).transcribe(mesh)
    shooter = shooting_solver(model, analysis=analysis) if refine_tol is not None else None
    sim = Simulator(model, ShootingOptions(n_wingbeats=n_wingbeats, n_average=1, analysis=analysis))
    rows, curves = [], {}
    for case, c in cases.iterrows():
        params = dict(k_s=c.k_s, k_r=c.k_r, k_d=c.k_d, C_in=c.C_in)
        tr = sim.run(**params)
        # the transient's last wingbeat is the shooting guess (the solver would integrate it again)
        col = solver.solve(**params, guess=tr.last_cycles(1) if tr.success else "shooting")
        if not col.success:  # a failed solve is reported; the harmonic guess gets its chance
            alt = solver.solve(**params, guess="harmonic")
            col = alt if alt.success else col
        res, own, note, refine_s = col, solver, "", 0.0
        if shooter is not None:
            tic = time.perf_counter()
            res, note = refine_by_shooting(model, col, refine_tol, solver=shooter)
            refine_s = time.perf_counter() - tic
            own = shooter if res is not col else solver
        t_last, x_last = tr.last_cycles(1) if tr.success else (np.zeros(0), np.zeros((6, 0)))
        gap = math.nan
        if res.success and tr.success:
            gap = float(np.max(np.abs(x_last - trajectory(own, res, t_last))))
        lands = bool(res.success and tr.success and abs(tr.L / res.L - 1) < LAND_TOL
                     and abs(tr.PL / res.PL - 1) < LAND_TOL)
        tol = REFINE_TOL if refine_tol is None else refine_tol
        row = dict(case=case, found=bool(res.success), L=res.L, PL=res.PL, L_transient=tr.L, PL_transient=tr.PL,
                   periodicity_residual=res.periodicity_residual,
                   residual_ok=bool(res.success and res.periodicity_residual <= tol),
                   max_floquet_modulus=res.max_floquet_modulus, stable=res.stable,
                   mesh=describe_transcription(res.transcription), refined=res is not col,
                   refine_note=note or "not attempted (refine_tol=None)", solve_s=res.solve_s, status=res.status,
                   L_paper=c.L, PL_paper=c.PL, L_minus_paper=res.L - c.L, PL_minus_paper=res.PL - c.PL,
                   transient_lands=lands, transient_state_gap=gap, guess=res.guess, iterations=res.iterations,
                   trajectory_error=res.trajectory_error,
                   stroke_amp_deg=math.degrees(res.amplitudes.get("phi", math.nan)),
                   rotation_amp_deg=math.degrees(res.amplitudes.get("psi", math.nan)),
                   deviation_amp_deg=math.degrees(res.amplitudes.get("theta", math.nan)),
                   collocation_status=col.status, collocation_residual=col.periodicity_residual,
                   L_collocation=col.L, PL_collocation=col.PL,
                   collocation_max_floquet_modulus=col.max_floquet_modulus, collocation_solve_s=col.solve_s,
                   refine_s=refine_s, transient_status=tr.status, build_s=solver.build_s)
        rows.append(row)
        curves[case] = (res, t_last - (t_last[0] if t_last.size else 0.0), x_last)
    return rows, curves, solver


def plot_cycles(curves: dict, path):
    """phi, theta, psi [deg] of each case's periodic cycle beside its transient's last wingbeat.

    ``curves`` maps a case to ``(result, t, x)`` of :func:`find_cycles` (the cycle, and the
    transient's last wingbeat: t [wingbeats], x [rad]). Returns the saved figure.
    """
    names = (("phi", 0), ("theta", 1), ("psi", 2))
    fig = Figure(figsize=(3.2 * len(curves), 7))
    axes = fig.subplots(3, len(curves), sharex=True, squeeze=False)
    for j, (case, (res, t_tr, x_tr)) in enumerate(curves.items()):
        for i, (name, row) in enumerate(names):
            ax = axes[i, j]
            if res.success:
                ax.plot(res.t, np.degrees(res.x[row]), lw=2, label="periodic cycle")
            if t_tr.size:
                ax.plot(t_tr, np.degrees(x_tr[row]), "--", lw=1.2, label="transient, wingbeat 40")
            if i == 0:
                by = res.transcription.get("method", "").replace("_", " ")
                ax.set_title(f"{case}: {'stable' if res.stable else 'unstable' if res.success else 'failed'} ({by})",
                             fontsize=9)
            if j == 0:
                ax.set_ylabel(f"{name} [deg]")
            if i == 2:
                ax.set_xlabel("t [wingbeats]")
    for ax in axes[0]:  # the first case that drew something (a failed case with no transient draws nothing)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
            break
    for ax in axes.flat:
        if not ax.lines:
            ax.text(0.5, 0.5, "no cycle and\nno transient", ha="center", va="center", transform=ax.transAxes,
                    fontsize=8, color="0.4")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    return fig


def summary_lines(df: pd.DataFrame) -> list[str]:
    lines = []
    for _, r in df.iterrows():
        periodic = bool(r.found)
        verdict = ("stable" if r.stable else "UNSTABLE") if periodic else "no periodic orbit found"
        land = "lands on it" if r.transient_lands else "does NOT land on it (within 0.5 %)"
        accuracy = "meets" if r.residual_ok else "MISSES"
        lines.append(f"{r.case}: periodic orbit {'found' if periodic else 'not found'} by {r.mesh} ({r.status}), "
                     f"{verdict} (max |mu| = {r.max_floquet_modulus:.4f}); the 40-wingbeat transient {land}: "
                     f"L {r.L:.4f} vs {r.L_transient:.4f}, PL {r.PL:.4f} vs {r.PL_transient:.4f}; "
                     f"paper L {r.L_paper:.2f}, PL {r.PL_paper:.4f} (ours minus paper: "
                     f"{r.L_minus_paper:+.3f}, {r.PL_minus_paper:+.4f}); residual {r.periodicity_residual:.1e} "
                     f"({accuracy} {REFINE_TOL:g}; collocation {r.collocation_residual:.1e}; {r.refine_note})")
    return lines


def main(argv=None) -> int:
    started = time.perf_counter()
    parser = make_parser(STUDY, __doc__.splitlines()[0])
    args = parser.parse_args(argv)
    spec = spec_from_args(parser, args)
    analysis = analysis_from_args(parser, args)
    mesh = Collocation(n_intervals=20, degree=4) if args.quick else Collocation(n_intervals=40, degree=4)
    out = prepare_out(parser, args, STUDY, spec, {"mesh": mesh.describe(), "refine_tol": REFINE_TOL,
                                                   "mesh_refinement": not args.quick}, analysis)
    model = spec.build()
    cases = paper.table_ii()
    rows, curves, solver = find_cycles(cases, mesh, model, refine_tol=REFINE_TOL, analysis=analysis)
    df = pd.DataFrame(rows)
    cols = list(COLUMNS) + [c for c in df.columns if c not in COLUMNS]
    extra = dict(mesh=mesh.describe(), build_s=solver.build_s, refine_tol=REFINE_TOL,
                 refine=describe_transcription(shooting_solver(model).transcription.describe()))
    ref = None
    if not args.quick:
        r3 = cases.loc["R3"]
        meshes = [Collocation(n, 4) for n in (10, 20, 40, 80)] + [Collocation(20, d) for d in (2, 3, 5, 6)]
        cycle = curves["R3"][0]
        # the R3 cycle found above is the reference and every mesh's guess: under the paper-implied
        # drive the first-harmonic guess reaches no orbit (every mesh then lands somewhere else)
        kw = dict(reference=cycle, guess=(cycle.t, cycle.x)) if cycle.success else {}
        ref = mesh_refinement(model, dict(k_s=r3.k_s, k_r=r3.k_r, k_d=r3.k_d, C_in=r3.C_in), meshes, **kw)
        orders = [f"{r['order']:.1f}" for r in ref if not math.isnan(r["order"])]
        extra["refinement_orders_degree4"] = orders
        print("mesh refinement (R3, Radau degree 4, intervals doubling): observed orders " + ", ".join(orders))
        for r in ref:
            print(f"  N={r['n_intervals']:3d} d={r['degree']}: L {r['L']:.8f} PL {r['PL']:.8f} rel. error {r['error']:.1e}")

    # every result file, written once everything is computed, or (a Ctrl-C before this block)
    # none: not this run's limit_cycles.csv beside the last run's mesh_refinement.csv
    with deferred_interrupt():
        write_csv(df[cols], out / "limit_cycles.csv", index=False)
        plot_cycles(curves, out / "limit_cycles.png")
        if ref is not None:
            write_csv(pd.DataFrame(ref), out / "mesh_refinement.csv", index=False)
        written = write_run_record(out, STUDY, spec=spec, analysis=analysis,
                                   solver_options=solver.problem.options.as_dict(), started=started, extra=extra)
    print("\n".join(summary_lines(df)))
    print(f"wrote {', '.join(str(out / n) for n in written)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_main(main))
