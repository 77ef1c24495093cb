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

A case whose integration fails is reported in its row and left out of the figures
(drawn by ``studies.plots.cases``).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from dynamics import Model, ModelSpec, build_model
from dynamics.equations import PARAM_NAMES
from ocp import ShootingOptions, SimulationResult, Simulator
from ocp.analysis import Analysis
from ocp.interrupt import deferred_interrupt
from ocp.simulate.shooting import INTEGRATORS

from . import paper
from .atomic import write_csv
from .cli import analysis_from_args, make_parser, run_main, spec_from_args
from .plots import SNAPSHOT_STEP
from .plots.cases import figure_angles, figure_chords, figure_lift, figure_tip_paths
from .records import prepare_out, write_run_record

STUDY = "cases"
COLUMNS = ["case", "C_in", "k_s", "k_r", "k_d", "L", "PL", "L_paper", "PL_paper",
           "stroke_amp_deg", "rotation_amp_deg", "deviation_min_deg", "deviation_max_deg", "status",
           "L_diff", "L_ratio", "PL_diff", "PL_ratio", "power_balance"]
KINEMATICS_COLUMNS = ["case", "quantity", "relation", "ours", "paper", "difference", "claim_holds"]
FIGURES = ("fig5_angles.png", "fig6_chords.png", "tip_paths.png", "lift.png")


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
                             figure_span_station_r_hat=r_hat, snapshot_step_wingbeats=SNAPSHOT_STEP))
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
