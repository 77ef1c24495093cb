"""Benchmark: the full six-C_in category B optimization by collocation.

    python benchmarks/bench_category.py [--category B] [--c-in 17 19 21 23 25 27] [--min-lift 1]
        [--quick] [--threshold] [--workers 1] [--cache-dir DIR]

``--cache-dir``: the NLP solvers are built into an empty folder (cold) and then loaded from it
(warm) by a second optimizer in the same run; both builds are printed with their ratio, and
the study's total with the warm build. Without it, one optimizer, no cache.

Prints the NLP build time, the wall time of every C_in (scan, starts, Floquet and transient
checks included) and of the whole study, each also as a ratio to a baseline measured in
the same run: one 40-wingbeat CVODES transient at R3 (the cost unit of the GA + NM baseline,
which needs hundreds of them per C_in). Target: under 30 s for all six on 2 cores.
"""
from __future__ import annotations

import argparse
import sys
import time

from dynamics import build_model
from ocp.simulate.shooting import ShootingOptions, Simulator
from ocp.optimize.stiffness import StiffnessOptimizer, optimize_category
from studies import paper
from studies.category import stiffness_options

TARGET_S = 30.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--category", choices=("A", "B"), default="B")
    ap.add_argument("--c-in", type=float, nargs="+", default=list(paper.TABLE_IV_C_IN))
    ap.add_argument("--min-lift", type=float, default=1.0)
    ap.add_argument("--quick", action="store_true", help="the studies' --quick options (coarse mesh)")
    ap.add_argument("--threshold", action="store_true", help="also time the C_in threshold search")
    ap.add_argument("--cache-dir", default=None, help="measure a cold and a warm NLP cache in this folder (emptied)")
    ap.add_argument("--workers", type=int, default=1,
                    help="processes running the starts side by side (StiffnessOptions.workers; 0: every core)")
    args = ap.parse_args(argv)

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
