"""Benchmark: collocation vs the paper's GA + Nelder-Mead, head to head on C_in = 21, A and B.

    python benchmarks/bench_head_to_head.py [--c-in 21] [--min-lift 1 0.08] [--categories A B]
        [--population 20] [--generations 5] [--nm-evals 100] [--workers 0] [--seed 0] [--repeat 3] [--quick]

``--workers`` (default 0: every core) applies to both methods: the baseline's population and
the collocation optimizer's side-by-side starts and checks (``StiffnessOptions.workers``).

One run does both methods on every (min_lift, category) and prints for each: best PL, its L,
the model evaluations (GA + NM) or NLP iterations (collocation, summed over its starts), the
wall time and the ratio of wall times ga-nm / collocation three ways: the collocation
optimizer alone (scan + start guesses + Ipopt, ``extra["optimize_s"]``; the baseline runs no
verification, all its time is optimizing), with the checks of its optimum (Floquet stability,
40-wingbeat CVODES transient, Fourier analysis: ``solve_s``, the ``wall_ratio`` of
methods.csv), and with building the collocation NLPs too (built once per category and
min_lift, then reused for every C_in, as a study amortizes it over six C_in).

Target (issue 5): collocation's PL at least the baseline's (to 0.5 %) at least 50x faster.
With the literal model L >= 1 (the paper's constraint) is infeasible at C_in = 21 for both
methods: there both report their best attainable L, which is what is compared. A smaller
min_lift (default second value 0.08) is feasible and is NOT the paper's constraint.
"""
from __future__ import annotations

import argparse
import sys
import time

from bench_baseline import add_baseline_arguments, baseline_options, head_to_head

from ocp.optimize import compare
from ocp.optimize.problem import StiffnessProblem
from ocp.optimize.stiffness import StiffnessOptimizer
from studies.category import stiffness_options


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_baseline_arguments(ap)
    ap.add_argument("--min-lift", type=float, nargs="+", default=[1.0, 0.08],
                    help="lower bounds on L, one head to head each (default 1 = the paper's, and 0.08)")
    ap.add_argument("--repeat", type=int, default=3,
                    help="collocation runs per problem (deterministic: the same result each time); the run with "
                         "the median optimizing time is reported, against the baseline's one run (default 3)")
    ap.add_argument("--quick", action="store_true",
                    help="GA 6x2 + 10 NM on 6-wingbeat transients, collocation on the quick study's mesh (a smoke run)")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error("--repeat must be >= 1")
    ga = baseline_options(args)
    so = stiffness_options(args.quick, args.workers)
    sh = ga.shooting
    print(f"head to head at C_in = {args.c_in:g}, categories {' '.join(args.categories)}, "
          f"min_lift {' and '.join(f'{m:g}' for m in args.min_lift)}")
    print(f"  ga-nm: population {ga.population}, {ga.generations} generations, NM <= {ga.nm_max_evaluations} "
          f"evaluations, {ga.n_workers} worker(s), {sh.n_wingbeats}-wingbeat transients (last {sh.n_average} "
          f"averaged), seed {ga.seed}")
    print(f"  collocation: {so.collocation.describe()}, tol {so.tol:g}, {ga.n_workers} process(es) (starts side by "
          f"side), starts R3 + scan ({so.scan_scheme} scheme "
          f"requested) + max-L point; checks (Floquet, {so.transient.n_wingbeats}-wingbeat CVODES transient, Fourier) "
          f"timed apart: ratio 'opt' = optimizer alone, 'all' = checks included")
    tic = time.perf_counter()
    summary = []
    for min_lift in args.min_lift:
        note = "the paper's constraint" if min_lift == 1 else "NOT the paper's constraint L >= 1"
        print(f"\n=== min_lift = {min_lift:g} ({note}) ===")
        optimizers, build_s = {}, {}
        for cat in args.categories:
            t0 = time.perf_counter()
            optimizers[cat] = StiffnessOptimizer(cat, options=so, min_lift=min_lift)
            build_s[cat] = time.perf_counter() - t0
        problems = [StiffnessProblem(cat, args.c_in, min_lift=min_lift) for cat in args.categories]
        spread = {}

        def collocation(p):
            runs = sorted((optimizers[p.category].optimize(p) for _ in range(args.repeat)),
                          key=lambda r: r.extra["optimize_s"])
            spread[p.category] = [r.extra["optimize_s"] for r in runs]
            return runs[len(runs) // 2]

        pairs = head_to_head(problems, ga, collocation=collocation, progress=None)
        for o in optimizers.values():
            o.close()
        rows = compare.comparison_rows([c for _, c in pairs], [b for b, _ in pairs])
        for base, coll in pairs:
            b = build_s[coll.category]
            r = next(x for x in rows if x["case"] == coll.case and x["method"] == compare.COLLOCATION)
            with_build = base.solve_s / (coll.solve_s + b)
            print(f"  {coll.case}: collocation scan scheme {coll.extra.get('scan_scheme', '?')}; wall "
                  f"{coll.solve_s:.2f} s = optimize {r['optimize_s']:.2f} s (Ipopt {r['nlp_s']:.2f} s summed over the starts) + "
                  f"checks {r['check_s']:.2f} s; NLP build {b:.2f} s; ratio ga-nm/collocation: optimizer alone "
                  f"{r['optimize_ratio']:.1f}x, checks included {r['wall_ratio']:.1f}x, checks and build "
                  f"included {with_build:.1f}x; optimizing times of the {args.repeat} runs "
                  f"{', '.join(f'{t:.2f}' for t in spread[coll.category])} s (median reported)")
            summary.append((min_lift, coll.case, r, base, coll, with_build))
    print("\nsummary (min_lift, case: ga-nm vs collocation; ratio = ga-nm / collocation wall time, 'opt' = "
          "collocation's optimizer alone, 'all' = with its checks, 'build' = with checks and NLP build):")
    for min_lift, case, r, base, coll, with_build in summary:
        note = "" if min_lift == 1 else " [not the paper's L >= 1]"
        print(f"  L >= {min_lift:g}{note} {case}: ga-nm {base.status}, PL {base.PL:.5g}, L {base.L:.4g}, "
              f"{base.n_evaluations} evaluations, {base.solve_s:.1f} s | collocation {coll.status}, PL {coll.PL:.5g} "
              f"(transient {coll.PL_transient:.5g}), L {coll.L:.4g}, {compare.nlp_iterations(coll)} iterations, "
              f"{coll.solve_s:.2f} s ({r['optimize_s']:.2f} s optimizing + {r['check_s']:.2f} s checks) | ratio opt "
              f"{r['optimize_ratio']:.1f}x, all {r['wall_ratio']:.1f}x, build {with_build:.1f}x; "
              f"{r['compared']}: collocation - ga-nm = "
              f"{r['PL_diff_percent'] if r['compared'] == 'PL' else r['L_diff_percent']:+.2f} %; "
              f"target met: optimizer alone {r['target_met_optimize']}, checks included {r['target_met']}")
    print(f"\ntotal wall time {time.perf_counter() - tic:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
