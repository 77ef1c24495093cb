"""Benchmark: collocation vs the paper's GA + Nelder-Mead and vs CMA-ES on the RK4 transient, head to head.

    python benchmarks/bench_head_to_head.py [--methods collocation ga-nm cma-es] [--c-in 17 21 27]
        [--seeds 0 1 2] [--min-lift 1 0.08] [--categories A B] [--population 20] [--generations 5]
        [--nm-evals 100] [--workers 0] [--repeat 3] [--cma-budget 10] [--cma-restarts 9]
        [--cma-max-evals 1000000] [--out FILE.png] [--quick]

``--workers`` (default 0: every core) applies to the GA's population and to the collocation
optimizer's side-by-side starts and checks (``StiffnessOptions.workers``); CMA-ES evaluates in
this process. ``--seed N`` is ``--seeds N``. BLAS runs single-threaded unless the environment
says otherwise (``OPENBLAS_NUM_THREADS`` ...): every transient ends in a small least-squares
Fourier fit, and one thread per process keeps a BLAS thread pool from competing with the
methods' own processes for the cores, for every method alike.

Collocation vs GA + Nelder-Mead (the GA's first seed), per (min_lift, category, C_in): best PL,
its L, the model evaluations (GA + NM) or NLP iterations (collocation, summed over its starts),
the wall time and the ratio of wall times ga-nm / collocation three ways: the collocation
optimizer alone (scan + start guesses + Ipopt, ``extra["optimize_s"]``; the baseline runs no
verification, all its time is optimizing), with the checks of its optimum (Floquet stability,
40-wingbeat CVODES transient, Fourier analysis: ``solve_s``, the ``wall_ratio`` of
methods.csv), and with building the collocation NLPs too (built once per category and
min_lift, then reused for every C_in, as a study amortizes it over six C_in). Target
(``studies.category.PL_RTOL``, ``MIN_SPEEDUP``): collocation's PL at least the baseline's (to
0.5 %) at least 50x faster.

CMA-ES (``ocp.optimize.cmaes``: sigma0 0.25 on the unit box from R3, the compiled RK4 transient
as the objective) is the stronger yardstick. Its wall-time budget is ``--cma-budget``
(10) times collocation's wall time on the same problem, used by IPOP restarts
(``--cma-restarts``). Every method's reported point gets the same verification
(``ocp.optimize.baseline.check_orbit``: the periodic orbit by CVODES single shooting from the
CVODES transient's last wingbeat, Floquet stability, the transient from rest within
``transient_rtol``); collocation's point is checked so too, after its own checks and not timed
in its wall time. A method's verified PL is that orbit's PL.

Time to target: the time to reach within 1e-4 (relative) of the best verified PL any method
found, and verify it. Collocation: its wall time (its checks included) when its verified PL is
that close. GA / CMA-ES: the wall time at which its best-so-far history first reached that PL
(or its reported point, whose transient PL may sit just below the orbit's), plus the time of
its reported point's verification, when that point passed and its verified PL is that close;
"never" otherwise or when later than 10x collocation's wall time. The CMA-ES targets
(``SPEEDUP``, ``PL_MARGIN``): category A, collocation reaches the best verified PL at least 2x
sooner than CMA-ES reaches and verifies it (median over the seeds; a higher PL found by CMA-ES
alone fails it); category B, collocation's verified PL at least 20 % above the best CMA-ES
verifies in its 10x budget, or, where CMA-ES's best lies less than 20 % below it (the same
basin), collocation at least 2x sooner as in A (a higher PL verified by CMA-ES fails it). What
was measured is printed, met or not.

Where L >= min_lift is out of reach (the paper's L >= 1 is with some readings of the model) no
method has a verified feasible point: the CMA-ES targets are not assessed and the GA comparison
compares best attainable L. The second default min_lift, 0.08, is NOT the paper's constraint.
``--out`` (default
``<tempdir>/bench_head_to_head.png``): one PNG of anytime curves (best feasible PL so far
against wall time; reported points filled when verified, crosses when not).
"""
from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass, replace  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from bench_baseline import add_baseline_arguments, baseline_options, print_rows  # noqa: E402

from ocp.optimize import compare  # noqa: E402
from ocp.optimize.baseline import check_orbit, optimize_ga_nm  # noqa: E402
from ocp.optimize.problem import OptimumResult, StiffnessProblem  # noqa: E402
from ocp.optimize.stiffness import StiffnessOptimizer  # noqa: E402
from ocp.simulate.shooting import ShootingOptions  # noqa: E402
from ocp.status import Status  # noqa: E402
from studies import paper  # noqa: E402
from studies.category import MIN_SPEEDUP, PL_RTOL, stiffness_options  # noqa: E402

METHODS = ("collocation", "ga-nm", "cma-es")
REACH_RTOL = 1e-4
"""Relative distance from the best verified PL that counts as reaching it [-]."""
HORIZON_FACTOR = 10.0
"""Beyond this multiple of collocation's wall time a method "never" reaches the target."""
SPEEDUP = 2.0
"""The CMA-ES target: collocation reaches the best verified PL at least this many times sooner than CMA-ES."""
PL_MARGIN = 0.20
"""The CMA-ES target in category B: collocation's verified PL at least this fraction above CMA-ES's."""


@dataclass
class Run:
    """One method's result on one problem and the uniform verification of its reported point."""

    method: str
    seed: int | None
    result: OptimumResult
    check: dict
    """``check_orbit``'s summary (``accepted``, ``PL``, ``verdict``, ``check_s``), without the orbit."""

    @property
    def verified(self) -> bool:
        return Status.parse(self.result.status) is Status.OK and self.check.get("accepted") is True

    @property
    def verified_PL(self) -> float:
        return float(self.check["PL"]) if self.verified else math.nan

    @property
    def label(self) -> str:
        return self.method if self.seed is None else f"{self.method} seed {self.seed}"


def time_to_target(run: Run, target: float, horizon: float) -> float:
    """Wall time [s] at which ``run`` reached within REACH_RTOL of ``target`` and verified it
    (see the module docstring); inf for never or later than ``horizon``."""
    if not (run.verified and run.verified_PL >= target * (1 - REACH_RTOL)):
        return math.inf
    res = run.result
    if run.method == "collocation":
        t = res.solve_s
    else:
        threshold = min(target * (1 - REACH_RTOL), res.PL)
        t_reach = next((w for w, _, pl, _, feasible in res.history if feasible and pl >= threshold), math.inf)
        t = t_reach + res.extra.get("check_s", 0.0)
    return t if t <= horizon else math.inf


def _s(t: float) -> str:
    return f"{t:.2f} s" if math.isfinite(t) else "never"


def _median(values) -> float:
    return statistics.median(values) if values else math.nan


def targets(cat: str, runs: list[Run], target: float, horizon: float) -> tuple[bool | None, str]:
    """The CMA-ES target for one problem (module docstring): (met, or None when not assessed; the measured numbers)."""
    coll = [r for r in runs if r.method == "collocation"]
    cmas = [r for r in runs if r.method == "cma-es"]
    if not coll or not cmas:
        return None, "not assessed (needs collocation and cma-es)"
    if not math.isfinite(target):
        return None, "not assessed: no method verified a feasible point"
    coll = coll[0]
    t_c = time_to_target(coll, target, horizon)
    t_cma = [time_to_target(r, target, horizon) for r in cmas]
    med = _median(t_cma)
    ratio = f"{med / t_c:.2f}x" if math.isfinite(t_c) and math.isfinite(med) and t_c > 0 else "n/a"
    sooner = (f"time to the best verified PL {target:.5g}: collocation {_s(t_c)}, CMA-ES median {_s(med)} "
              f"(seeds {', '.join(_s(t) for t in t_cma)}); CMA-ES / collocation = {ratio}, needed >= {SPEEDUP:g}x")
    met_sooner = math.isfinite(t_c) and SPEEDUP * t_c <= med
    if cat == "A":
        return met_sooner, sooner
    p_c = coll.verified_PL
    verified_cma = [r.verified_PL for r in cmas if r.verified]
    p_cma = max(verified_cma) if verified_cma else math.nan
    if not coll.verified:
        return False, f"collocation verified no point (CMA-ES best verified PL {p_cma:.5g})"
    if not verified_cma:
        return True, (f"collocation verified PL {p_c:.5g}; CMA-ES verified no point in its "
                      f"{HORIZON_FACTOR:g}x budget")
    gain = p_c / p_cma - 1
    margin = (f"collocation verified PL {p_c:.5g} vs best CMA-ES verified {p_cma:.5g} "
              f"({100 * gain:+.1f} %, needed >= +{100 * PL_MARGIN:g} %)")
    if gain >= PL_MARGIN:
        return True, margin
    if p_cma > p_c * (1 + REACH_RTOL):
        return False, f"{margin}: CMA-ES verified a higher PL than collocation"
    # within 20 % below collocation's: the same basin, judged by time as in A
    return met_sooner, f"{margin}; same basin: {sooner}"


def uniform_check(res: OptimumResult, simulator, solver, verification) -> dict:
    """``check_orbit`` at collocation's reported point (not assessed when its status is not ok),
    ``solver`` its shooting NLP (built once for every check), judged by ``verification`` (a
    VerificationOptions)."""
    if Status.parse(res.status) is not Status.OK:
        return dict(accepted=None, verdict=f"not assessed: {res.status[:80]}", PL=math.nan, check_s=0.0)
    params = dict(k_s=res.k_s, k_r=res.k_r, k_d=res.k_d, C_in=res.C_in)
    chk = check_orbit(params, simulator, verification, solver=solver)
    chk.pop("result", None)
    return chk


def stochastic_check(res: OptimumResult) -> dict:
    """The GA's / CMA-ES's own verification (``check_orbit`` on its reported point)."""
    chk = dict(res.extra.get("orbit") or dict(accepted=None, verdict="not assessed"))
    chk.setdefault("PL", math.nan)
    return chk


def transient_options(quick: bool) -> ShootingOptions:
    """The transient of CMA-ES's evaluations and of every method's verification: 10 wingbeats
    (the last 3 averaged) for ``--quick``, else ``ShootingOptions()``'s 40 (the last 10)."""
    return ShootingOptions(n_wingbeats=10, n_average=3) if quick else ShootingOptions()


def cmaes_options(args, seed: int, wall_s: float):
    """The CMA-ES options of this run: :func:`transient_options`, ``wall_s`` of budget."""
    from ocp.optimize.cmaes import CMAESOptions
    from ocp.simulate.rk4 import SweepOptions
    return paper.r3_start(CMAESOptions(seed=seed, max_wall_s=wall_s, max_evaluations=args.cma_max_evals,
                                       restarts=args.cma_restarts,
                                       sweep=SweepOptions(steps_per_sample=2, shooting=transient_options(args.quick))))


def plot_anytime(blocks: list[dict], path: Path) -> Path:
    """One PNG: per (min_lift, category) row and C_in column, best feasible PL so far against wall time."""
    from matplotlib.figure import Figure

    from studies.atomic import save_figure

    rows = list(dict.fromkeys((b["min_lift"], b["category"]) for b in blocks))
    cols = list(dict.fromkeys(b["C_in"] for b in blocks))
    fig = Figure(figsize=(max(6.0, 4.6 * len(cols)), 3.8 * len(rows)))
    axes = fig.subplots(len(rows), len(cols), squeeze=False)
    colors = {"collocation": "k", "ga-nm": "tab:blue", "cma-es": "tab:red"}
    styles = ("-", "--", ":", "-.")
    for b in blocks:
        ax = axes[rows.index((b["min_lift"], b["category"]))][cols.index(b["C_in"])]
        for run in b["runs"]:
            res, color = run.result, colors[run.method]
            ls = styles[(run.seed or 0) % len(styles)]
            y_end = run.verified_PL if run.verified else res.PL
            if run.method != "collocation":
                curve = compare.baseline_curve(res)  # the best-so-far history, carried to solve_s
                shown = curve["feasible"] & np.isfinite(curve["PL"])
                if shown.any():
                    ax.step(curve["wall_s"][shown], curve["PL"][shown], where="post", color=color, ls=ls, lw=1.2,
                            label=run.label)
            if math.isfinite(y_end):
                ax.plot([res.solve_s], [y_end], "o" if run.verified else "x", color=color,
                        mfc=color if run.verified else "none",
                        label=run.label if run.method == "collocation" else None)
        if math.isfinite(b["horizon"]):
            ax.axvline(b["horizon"], color="0.6", ls=":", lw=1)
        if math.isfinite(b["target"]):
            ax.axhline(b["target"], color="0.8", lw=0.8)
        ax.set_xscale("log")
        ax.set_title(f"{b['category']}, C_in = {b['C_in']:g}, L >= {b['min_lift']:g}", fontsize=9)
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel("best feasible PL so far [s/m]")
        ax.legend(fontsize=6, loc="lower right")
    fig.suptitle("anytime PL; o: reported point verified, x: not;\ndotted: 10x collocation's wall time", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], conflict_handler="resolve")
    add_baseline_arguments(ap)
    ap.add_argument("--c-in", type=float, nargs="+", default=[17.0, 21.0, 27.0],
                    help="input torque coefficients (default 17 21 27)")
    ap.add_argument("--seeds", type=int, nargs="+", default=None,
                    help="seeds of the stochastic methods, one run each (default 0 1 2)")
    ap.add_argument("--seed", type=int, default=None, help="one seed: the same as --seeds SEED")
    ap.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS)
    ap.add_argument("--min-lift", type=float, nargs="+", default=[1.0, 0.08],
                    help="lower bounds on L, one head to head each (default 1 = the paper's, and 0.08)")
    ap.add_argument("--repeat", type=int, default=3,
                    help="collocation runs per problem (deterministic: the same result each time); the run with "
                         "the median optimizing time is reported, against the baseline's one run (default 3)")
    ap.add_argument("--cma-budget", type=float, default=HORIZON_FACTOR,
                    help="CMA-ES wall-time budget as a multiple of collocation's wall time (default 10)")
    ap.add_argument("--cma-wall", type=float, default=150.0,
                    help="CMA-ES wall-time budget [s] when collocation is not run (default 150)")
    ap.add_argument("--cma-restarts", type=int, default=None,
                    help="CMA-ES IPOP restarts within the budget (default 9; --quick: 0)")
    ap.add_argument("--cma-max-evals", type=int, default=1_000_000,
                    help="CMA-ES evaluation budget (default 1000000: the wall-time budget decides)")
    ap.add_argument("--out", type=Path, default=Path(tempfile.gettempdir()) / "bench_head_to_head.png",
                    help="PNG of the anytime curves (default <tempdir>/bench_head_to_head.png)")
    ap.add_argument("--quick", action="store_true",
                    help="GA 6x2 + 10 NM on 6-wingbeat transients, CMA-ES on 10-wingbeat ones without restarts, "
                         "collocation on the quick study's mesh (a smoke run)")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error("--repeat must be >= 1")
    if args.seeds is not None and args.seed is not None:
        ap.error("give --seeds or --seed, not both")
    if not args.cma_budget > 0 or not args.cma_wall > 0:
        ap.error("--cma-budget and --cma-wall must be > 0")
    seeds = args.seeds if args.seeds is not None else ([args.seed] if args.seed is not None else [0, 1, 2])
    if args.cma_restarts is None:
        args.cma_restarts = 0 if args.quick else 9
    methods = [m for m in METHODS if m in args.methods]
    args.seed = seeds[0]
    ga = baseline_options(args)
    so = stiffness_options(args.quick, args.workers)
    sh = ga.shooting
    print(f"head to head at C_in = {' '.join(f'{c:g}' for c in args.c_in)}, categories {' '.join(args.categories)}, "
          f"min_lift {' and '.join(f'{m:g}' for m in args.min_lift)}; methods {' '.join(methods)}; "
          f"seeds {' '.join(map(str, seeds))}")
    if "ga-nm" in methods:
        print(f"  ga-nm: population {ga.population}, {ga.generations} generations, NM <= {ga.nm_max_evaluations} "
              f"evaluations, {ga.n_workers} worker(s), {sh.n_wingbeats}-wingbeat transients (last {sh.n_average} "
              f"averaged), seed {ga.seed}" + (f" (and {' '.join(map(str, seeds[1:]))})" if len(seeds) > 1 else ""))
    if "collocation" in methods:
        print(f"  collocation: {so.collocation.describe()}, tol {so.tol:g}, {ga.n_workers} process(es) (starts side by "
              f"side), starts R3 + scan ({so.scan_scheme} scheme "
              f"requested) + max-L point; checks (Floquet, {so.verification.transient.n_wingbeats}-wingbeat CVODES "
              f"transient, Fourier) timed apart: ratio 'opt' = optimizer alone, 'all' = checks included")
    if "cma-es" in methods:
        from ocp.optimize.cmaes import _require_cma
        _require_cma()  # imported here, before any clock starts: no method's wall time includes cma's first import
    cma_probe = cmaes_options(args, seeds[0], 1.0) if "cma-es" in methods else None
    if cma_probe is not None:
        sw = cma_probe.sweep
        budget = (f"{args.cma_budget:g}x collocation's wall time" if "collocation" in methods
                  else f"{args.cma_wall:g} s")
        print(f"  cma-es: sigma0 {cma_probe.sigma0:g} from R3, {sw.scheme} ({sw.steps_per_sample} steps per sample, "
              f"compiled when a C compiler is found) {sw.shooting.n_wingbeats}-wingbeat transients (last "
              f"{sw.shooting.n_average} averaged), CVODES where RK4 fails; budget {budget}, "
              f"{args.cma_restarts} IPOP restart(s), <= {args.cma_max_evals} evaluations; 1 process")
    verify_sh = transient_options(args.quick)
    print(f"  every reported point verified by check_orbit ({verify_sh.n_wingbeats}-wingbeat CVODES transient, "
          f"single-shooting orbit, Floquet margin {so.verification.stability_margin:g}, "
          f"transient rtol {so.verification.transient_rtol:g}); "
          f"time to target: within {REACH_RTOL:g} of the best verified PL, 'never' beyond "
          f"{HORIZON_FACTOR:g}x collocation's wall time")
    tic = time.perf_counter()
    summary, blocks = [], []
    checker = shooter = None
    for min_lift in args.min_lift:
        note = "the paper's constraint" if min_lift == 1 else "NOT the paper's constraint L >= 1"
        print(f"\n=== min_lift = {min_lift:g} ({note}) ===", flush=True)
        for cat in args.categories:
            optimizer, build_s = None, 0.0
            if "collocation" in methods:
                t0 = time.perf_counter()
                optimizer = StiffnessOptimizer(cat, options=so, min_lift=min_lift, **paper.problem_args(cat))
                build_s = time.perf_counter() - t0
            try:
                for c_in in args.c_in:
                    prob = paper.stiffness_problem(cat, c_in, min_lift=min_lift)
                    case = paper.case_name(cat, c_in)
                    runs, coll, spread = [], None, []
                    if optimizer is not None:
                        reps = sorted((optimizer.optimize(prob, case=case) for _ in range(args.repeat)),
                                      key=lambda r: r.extra["optimize_s"])
                        spread = [r.extra["optimize_s"] for r in reps]
                        coll = reps[len(reps) // 2]
                        if checker is None:
                            from ocp.periodic.problem import shooting_solver
                            from ocp.simulate.shooting import Simulator
                            checker = Simulator(optimizer.model, verify_sh)
                            shooter = shooting_solver(checker.model, analysis=checker.options.analysis)
                        runs.append(Run("collocation", None, coll, uniform_check(coll, checker, shooter,
                                                                                 so.verification)))
                    if "ga-nm" in methods:
                        for seed in seeds:
                            res = optimize_ga_nm(prob, replace(ga, seed=seed), progress=None, case=case)
                            runs.append(Run("ga-nm", seed, res, stochastic_check(res)))
                    horizon = HORIZON_FACTOR * coll.solve_s if coll is not None else math.inf
                    if "cma-es" in methods:
                        from ocp.optimize.cmaes import optimize_cmaes
                        wall = args.cma_budget * coll.solve_s if coll is not None else args.cma_wall
                        for seed in seeds:
                            res = optimize_cmaes(prob, cmaes_options(args, seed, wall), progress=None, case=case)
                            runs.append(Run("cma-es", seed, res, stochastic_check(res)))
                    block = report_problem(prob, runs, horizon, coll, spread, build_s, args, summary)
                    blocks.append(block)
            finally:
                if optimizer is not None:
                    optimizer.close()
    if any(s[0] == "ga" for s in summary):
        print("\nsummary (min_lift, case: ga-nm vs collocation; ratio = ga-nm / collocation wall time, 'opt' = "
              "collocation's optimizer alone, 'all' = with its checks, 'build' = with checks and NLP build):")
        for kind, line in summary:
            if kind == "ga":
                print(line)
    print(f"\nCMA-ES targets (collocation vs CMA-ES; A: collocation >= {SPEEDUP:g}x sooner to the verified "
          f"optimum; B: verified PL >= +{100 * PL_MARGIN:g} % over CMA-ES's best in its budget, or in the same "
          f"basin >= {SPEEDUP:g}x sooner):")
    for b in blocks:
        met = {True: "met", False: "NOT met", None: "not assessed"}[b["met"]]
        print(f"  L >= {b['min_lift']:g} {b['case']}: {met}: {b['why']}")
    judged = [b["met"] for b in blocks if b["met"] is not None]
    print(f"  {sum(judged)} of {len(judged)} assessed targets met ({len(blocks) - len(judged)} not assessed)")
    if blocks:
        path = plot_anytime(blocks, args.out)
        print(f"\nanytime curves: {path}")
    print(f"\ntotal wall time {time.perf_counter() - tic:.1f} s")
    return 0


def report_problem(prob: StiffnessProblem, runs: list[Run], horizon: float, coll: OptimumResult | None,
                   spread: list[float], build_s: float, args, summary: list) -> dict:
    """Print one problem's results, the GA comparison and the time-to-target table; its block for the figure."""
    case = paper.case_name(prob.category, prob.C_in)
    ml = prob.min_lift
    print_rows([r.result for r in runs])
    base = next((r.result for r in runs if r.method == "ga-nm"), None)
    if coll is not None and base is not None:
        r = next(x for x in compare.comparison_rows([coll], [base], PL_RTOL, MIN_SPEEDUP) if x["method"] == compare.COLLOCATION)
        with_build = base.solve_s / (coll.solve_s + build_s)
        print(f"  {case}: collocation scan scheme {coll.extra.get('scan_scheme', '?')}; wall "
              f"{coll.solve_s:.2f} s = optimize {r['optimize_s']:.2f} s (Ipopt {r['nlp_s']:.2f} s summed over the "
              f"starts) + checks {r['check_s']:.2f} s; NLP build {build_s:.2f} s; ratio ga-nm/collocation: optimizer "
              f"alone {r['optimize_ratio']:.1f}x, checks included {r['wall_ratio']:.1f}x, checks and build "
              f"included {with_build:.1f}x; optimizing times of the {args.repeat} runs "
              f"{', '.join(f'{t:.2f}' for t in spread)} s (median reported)")
        note = "" if ml == 1 else " [not the paper's L >= 1]"
        summary.append(("ga", (
            f"  L >= {ml:g}{note} {case}: ga-nm {base.status}, PL {base.PL:.5g}, L {base.L:.4g}, "
            f"{base.n_evaluations} evaluations, {base.solve_s:.1f} s | collocation {coll.status}, PL {coll.PL:.5g} "
            f"(transient {coll.PL_transient:.5g}), L {coll.L:.4g}, {compare.nlp_iterations(coll)} iterations, "
            f"{coll.solve_s:.2f} s ({r['optimize_s']:.2f} s optimizing + {r['check_s']:.2f} s checks) | ratio opt "
            f"{r['optimize_ratio']:.1f}x, all {r['wall_ratio']:.1f}x, build {with_build:.1f}x; "
            f"{r['compared']}: collocation - ga-nm = "
            f"{r['PL_diff_percent'] if r['compared'] == 'PL' else r['L_diff_percent']:+.2f} %; "
            f"target met: optimizer alone {r['target_met_optimize']}, checks included {r['target_met']}")))
    verified = [r for r in runs if r.verified]
    best = max(verified, key=lambda r: r.verified_PL) if verified else None
    target = best.verified_PL if best is not None else math.nan
    if best is not None:
        print(f"  {case} (L >= {ml:g}): best verified PL {target:.6g} ({best.label}); within {REACH_RTOL:g}: "
              f"PL >= {target * (1 - REACH_RTOL):.6g}; horizon {_s(horizon)}")
    else:
        print(f"  {case} (L >= {ml:g}): no method verified a feasible point")
    print(f"    {'method':<20} {'status':<10} {'verified':<9} {'PL verified':>12} {'PL reported':>12} "
          f"{'L':>8} {'evals':>7} {'wall':>9} {'check':>8} {'to target':>10}")
    for r in runs:
        res = r.result
        t = time_to_target(r, target, horizon) if best is not None else math.inf
        kind = Status.parse(res.status)
        print(f"    {r.label:<20} {kind.value if kind else res.status[:10]:<10} "
              f"{'yes' if r.verified else 'no':<9} {r.verified_PL:>12.6g} {res.PL:>12.6g} {res.L:>8.4g} "
              f"{res.n_evaluations:>7d} {res.solve_s:>7.2f} s {r.check.get('check_s', math.nan):>6.2f} s "
              f"{_s(t):>10}")
        if not r.verified:
            why = res.status if kind is not Status.OK else r.check.get("verdict", "")
            print(f"      -> {r.label} not verified: {why[:160]}")
    per_method = {}
    for r in runs:
        per_method.setdefault(r.method, []).append(r)
    for m, rs in per_method.items():
        pls = [r.verified_PL for r in rs if r.verified]
        ts = [time_to_target(r, target, horizon) for r in rs] if best is not None else []
        print(f"    {m}: best verified PL {max(pls) if pls else math.nan:.6g}, median wall "
              f"{_median([r.result.solve_s for r in rs]):.2f} s, time to target "
              f"{', '.join(_s(t) for t in ts) if ts else 'n/a'}")
    met, why = targets(prob.category, runs, target, horizon)
    print(f"    CMA-ES target: {({True: 'met', False: 'NOT met', None: 'not assessed'})[met]}: {why}", flush=True)
    return dict(min_lift=ml, category=prob.category, C_in=float(prob.C_in), case=case, runs=runs, target=target,
                horizon=horizon, met=met, why=why)


if __name__ == "__main__":
    sys.exit(main())
