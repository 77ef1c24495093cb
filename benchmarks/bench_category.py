"""Benchmark: the six-C_in category B optimization by collocation, or (--before-after) one A optimization before/after.

Without ``--before-after``: the full six-C_in category B optimization. With it: one category-A
optimization per C_in before and after the speed-ups of issue 25 (below).

    python benchmarks/bench_category.py [--category B] [--c-in 17 19 21 23 25 27] [--min-lift 1]
        [--quick] [--threshold] [--workers 1] [--cache-dir DIR]
    python benchmarks/bench_category.py --before-after [--category A] [--c-in 17 21 27] [--repeat 2]

``--before-after``: ``StiffnessOptimizer.optimize`` (refinement included) on the studies' problem
(``studies.category.stiffness_options``, warm NLP cache, a fresh optimizer per run, its build not
timed) "before", with ``refine_gain_rtol=0`` and ``candidate_transient="cvodes"`` (every candidate's
transient by CVODES, the trust-region re-solve always), and "after", the defaults, alternating,
``--repeat`` times each. Each run's phases: the NLPs loaded during the call, the Ipopt solves
(kept and discarded), the rest of the optimizing (scan, guesses, bookkeeping), the candidates'
checks (Floquet, transients, Fourier) and the refinement; then the reported PL, L, residual, max
|mu| and which orbit was reported. The summary gives each phase's median per mode and the ratio
after / before, measured in the same run; the load average is printed at start and end. BLAS runs
single-threaded unless the environment says otherwise (as in bench_head_to_head.py).

``--cache-dir``: the NLP solvers are built into an empty folder (cold) and then loaded from it
(warm) by a second optimizer in the same run; both builds are printed with their ratio, and
the study's total with the warm build. Without it, one optimizer, no cache.

Prints the NLP build time, the wall time of every C_in (scan, starts, Floquet and transient
checks included) and of the whole study, each also as a ratio to a baseline measured in
the same run: one 40-wingbeat CVODES transient at R3 (the cost unit of the GA + NM baseline,
which needs hundreds of them per C_in). Target: under 30 s for all six on 2 cores.
"""
from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")  # before numpy: a small lstsq on a spinning BLAS pool costs ~0.1 s

import argparse
import statistics
import sys
import time
from dataclasses import replace

from dynamics import build_model
from ocp.simulate.shooting import ShootingOptions, Simulator
from ocp.optimize.stiffness import StiffnessOptimizer, optimize_category
from studies import paper
from studies.category import stiffness_options

TARGET_S = 30.0
BEFORE_AFTER_C_IN = (17.0, 21.0, 27.0)
PHASES = ("nlp_load_s", "ipopt_s", "other_optimize_s", "candidate_checks_s", "refine_s", "wall_s")
"""The columns of one ``--before-after`` run [s]: the first five add up to ``wall_s`` (to bookkeeping)."""


def modes(options) -> dict:
    """``--before-after``'s two settings of ``options``: "before" (every candidate's transient by CVODES,
    the trust-region re-solve always) and "after" (``options`` as given)."""
    return {"before": replace(options, refine_gain_rtol=0.0, candidate_transient="cvodes"), "after": options}


def phase_split(res, wall: float, nlp_load: float) -> dict:
    """One ``--before-after`` row: ``res`` (an ``OptimumResult`` of ``optimize``) split into PHASES.

    ``wall`` [s] is the call's wall time and ``nlp_load`` [s] the build (cache load) of the NLPs
    first used during it; each attempt's kept and discarded Ipopt solves count once.
    """
    e = res.extra
    attempts = e.get("attempts", ())
    ipopt = sum(a.result.solve_s for a in attempts) + sum(d.solve_s for a in attempts for d in a.discarded)
    refine = e.get("refine_s", 0.0)
    trust = e.get("refine_trust", "")
    return dict(case=res.case, C_in=res.C_in, nlp_load_s=nlp_load, ipopt_s=ipopt,
                other_optimize_s=e.get("optimize_s", 0.0) - ipopt - nlp_load,
                candidate_checks_s=e.get("check_s", 0.0) - refine, refine_s=refine, wall_s=wall,
                PL=res.PL, L=res.L, residual=e.get("periodicity_residual"), max_mu=res.max_floquet_modulus,
                status=res.status, reported="exact orbit" if trust.startswith("exact orbit") else trust or "collocation")


def before_after(args, model) -> int:
    """The ``--before-after`` run: prints every run's row, then the medians and ratios (markdown)."""
    import numpy as np

    c_ins = args.c_in or BEFORE_AFTER_C_IN
    base = stiffness_options(args.quick, args.workers, "")
    settings = modes(base)
    print(f"category {args.category}, C_in {' '.join(f'{c:g}' for c in c_ins)}, min_lift {args.min_lift:g}, "
          f"{args.repeat} run(s) per mode, BLAS threads {os.environ.get('OPENBLAS_NUM_THREADS')}; "
          f"load average at start {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    rows = []
    for C in c_ins:
        for k in range(args.repeat):
            order = ("before", "after") if k % 2 == 0 else ("after", "before")
            for mode in order:
                opt = StiffnessOptimizer(args.category, model, settings[mode], min_lift=args.min_lift,
                                         **paper.problem_args(args.category))
                try:
                    built = set(opt.solvers._nlps)  # the NLPs first used inside the call are loaded there
                    tic = time.perf_counter()
                    res = opt.optimize(opt.problem(C), case=paper.case_name(args.category, C))
                    wall = time.perf_counter() - tic
                    load = sum(s.build_s for key, s in opt.solvers._nlps.items() if key not in built)
                finally:
                    opt.close()
                row = dict(mode=mode, run=k, **phase_split(res, wall, load))
                rows.append(row)
                print(f"  {row['case']} {mode:6s} run {k}: " + ", ".join(f"{p} {row[p]:.2f}" for p in PHASES)
                      + f"; PL {row['PL']:.7f}, L {row['L']:.7f}, residual {row['residual']:.2g}, "
                        f"max |mu| {row['max_mu']:.4f}, {row['reported']}, {row['status']}")
    print(f"load average at end {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print("\nMedians [s] per C_in (before -> after, ratio after / before); PL of the reported point:\n")
    print("| case | " + " | ".join(PHASES) + " | PL before | PL after | reported after |")
    print("|---|" + "---|" * (len(PHASES) + 3))
    for C in c_ins:
        mine = [r for r in rows if r["C_in"] == C]
        cells = []
        for p in PHASES:
            b = statistics.median(r[p] for r in mine if r["mode"] == "before")
            a = statistics.median(r[p] for r in mine if r["mode"] == "after")
            cells.append(f"{b:.2f} -> {a:.2f} ({a / b:.2f})" if b > 0.005 else f"{b:.2f} -> {a:.2f}")
        pl = {m: [r["PL"] for r in mine if r["mode"] == m] for m in ("before", "after")}
        spread = max(float(np.ptp(v)) for v in pl.values())
        rep = sorted({r["reported"] for r in mine if r["mode"] == "after"})
        print(f"| {mine[0]['case']} | " + " | ".join(cells) + f" | {pl['before'][0]:.6f} | {pl['after'][0]:.6f} | "
              f"{', '.join(rep)} |" + (f" (PL spread over runs {spread:.1g})" if spread > 0 else ""))
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before-after", action="store_true",
                    help="one optimization per C_in before and after the speed-ups (default category A, C_in 17 21 27)")
    ap.add_argument("--repeat", type=int, default=2, help="--before-after: runs per mode and C_in")
    ap.add_argument("--category", choices=("A", "B"), default=None)
    ap.add_argument("--c-in", type=float, nargs="+", default=None)
    ap.add_argument("--min-lift", type=float, default=1.0)
    ap.add_argument("--quick", action="store_true", help="the studies' --quick options (coarse mesh)")
    ap.add_argument("--threshold", action="store_true", help="also time the C_in threshold search")
    ap.add_argument("--cache-dir", default=None, help="measure a cold and a warm NLP cache in this folder (emptied)")
    ap.add_argument("--workers", type=int, default=1,
                    help="processes running the starts side by side (StiffnessOptions.workers; 0: every core)")
    args = ap.parse_args(argv)
    if args.before_after:
        args.category = args.category or "A"
        return before_after(args, build_model())
    args.category = args.category or "B"
    args.c_in = args.c_in or list(paper.TABLE_IV_C_IN)

    model = build_model()
    sim = Simulator(model, ShootingOptions(n_wingbeats=40, n_average=10))
    r3 = paper.r3_stiffness()
    sim.run(**r3, C_in=21.0)  # warm-up
    tic = time.perf_counter()
    sim.run(**r3, C_in=21.0)
    unit = time.perf_counter() - tic
    print(f"baseline: one 40-wingbeat CVODES transient at R3: {unit:.3f} s")

    t_all = time.perf_counter()
    if args.cache_dir is not None:
        import shutil
        shutil.rmtree(args.cache_dir, ignore_errors=True)
        cold = StiffnessOptimizer(args.category, model, stiffness_options(args.quick, args.workers, args.cache_dir),
                                  min_lift=args.min_lift, **paper.problem_args(args.category))
        cold.close()
        t_all = time.perf_counter()
        opt = StiffnessOptimizer(args.category, model, stiffness_options(args.quick, args.workers, args.cache_dir),
                                 min_lift=args.min_lift, **paper.problem_args(args.category))
        print(f"NLP build: cold {cold.build_s:.2f} s (empty cache), warm {opt.build_s:.2f} s (loaded): "
              f"ratio {cold.build_s / opt.build_s:.1f}x")
    else:
        opt = StiffnessOptimizer(args.category, model, stiffness_options(args.quick, args.workers),
                                 min_lift=args.min_lift, **paper.problem_args(args.category))
    print(f"build (the NLP of max PL and max L, {opt.options.collocation.describe()}, {opt.n_workers} worker(s)): "
          f"{opt.build_s:.2f} s "
          f"= {opt.build_s / unit:.1f} transients")
    results = optimize_category(opt, args.c_in, cases=paper.case_names(args.category, args.c_in))
    print(f"{'case':>6} {'C_in':>6} {'wall_s':>8} {'/transient':>10}  status")
    for r in results:
        print(f"{r.case:>6} {r.C_in:>6g} {r.solve_s:>8.2f} {r.solve_s / unit:>10.1f}  {r.status} ({r.starts})")
    if args.threshold:
        tic = time.perf_counter()
        thr = opt.lift_threshold(args.c_in[-1], start=results[-1])
        dt = time.perf_counter() - tic
        print(f"threshold search: {dt:.2f} s = {dt / unit:.1f} transients, {len(thr.path)} max-L solves, "
              f"C_in = {thr.C_in:.4g} ({thr.status})")
    opt.close()
    total = time.perf_counter() - t_all
    print(f"total category {args.category}, {len(results)} C_in (build included): {total:.2f} s "
          f"= {total / unit:.1f} transients; target < {TARGET_S:g} s: {'met' if total < TARGET_S else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
