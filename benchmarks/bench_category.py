"""Benchmark: the six-C_in category B optimization by collocation, or (--before-after) one A optimization before/after.

Without ``--before-after``: the full six-C_in category B optimization. With it: one category-A
optimization per C_in before and after the speed-ups of issue 25 (below). With
``--strategy-compare``: categories A and B by both strategies of the studies (below).

    python benchmarks/bench_category.py [--category B] [--c-in 17 19 21 23 25 27] [--min-lift 1]
        [--quick] [--threshold] [--workers 1] [--cache-dir DIR]
    python benchmarks/bench_category.py --before-after [--category A] [--c-in 17 21 27] [--repeat 2]
    python benchmarks/bench_category.py --strategy-compare [--category A|B] [--c-in 17 19 21 23 25 27] [--quick]

``--strategy-compare``: for each category (both unless ``--category``), the
studies' problem (``studies.category.stiffness_options``, warm NLP cache: the NLPs are built once
untimed first) by the multi-start (``optimize_category``: every C_in, the backward pass, the
refinement) and by continuation (``ocp.continuation.optima.follow_category`` with
``studies.category.CONTINUATION_OPTIONS``: the multi-start at the first C_in, the rest followed,
the same refinement), each with a fresh optimizer, in one run. Prints per C_in both PL (the
reported, refined rows), their gap, the largest relative stiffness gap (same branch when it is
at most ``OptimaOptions.jump_rtol``), then per strategy the Ipopt solves (every
``PeriodicSolver.solve`` call of the run: starts, the discarded relaxed solves, the shooting
refinement; counted in this process, so ``--workers 1``), the build and run wall times, and the
ratios; and the targets: PL within ``PL_ATOL`` at every C_in on the same branch, at least
``SOLVE_RATIO`` x fewer Ipopt solves, the six-C_in B study (build + run) within ``STUDY_TARGET_S``.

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
PL_ATOL = 1e-4
"""--strategy-compare: continuation reproduces the multi-start when PL agrees within this [s/m]."""
SOLVE_RATIO = 3.0
"""--strategy-compare: the multi-start's Ipopt solves over continuation's it needs [-]."""
STUDY_TARGET_S = 20.0
"""--strategy-compare: wall time of the six-C_in category B study by continuation (build + run, warm cache) [s]."""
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


class IpoptCount:
    """Counts every ``PeriodicSolver.solve`` call (one Ipopt run each) made in this process while
    entered: the class method is wrapped, and restored on exit."""

    def __enter__(self):
        from ocp.periodic.problem import PeriodicSolver

        self.n, self._cls, self._orig = 0, PeriodicSolver, PeriodicSolver.solve
        counter = self

        def solve(solver, *args, **kwargs):
            counter.n += 1
            return counter._orig(solver, *args, **kwargs)

        PeriodicSolver.solve = solve
        return self

    def __exit__(self, *exc):
        self._cls.solve = self._orig


def strategy_rows(multistart, continuation, jump_rtol: float) -> list[dict]:
    """Per C_in: both strategies' reported PL, the gap (continuation - multi-start; relative too),
    the largest relative stiffness gap, whether that is one branch (gap <= ``jump_rtol``) and
    whether PL agrees within PL_ATOL; ``multistart`` and ``continuation`` are OptimumResult lists
    in the same C_in order."""
    from ocp.continuation.optima import stiffness_gap

    rows = []
    for m, c in zip(multistart, continuation):
        k = lambda r: dict(k_s=r.k_s, k_r=r.k_r, k_d=r.k_d)  # noqa: E731
        gap = c.PL - m.PL
        kgap = stiffness_gap(k(c), k(m))
        both = m.status == "ok" and c.status == "ok"
        rows.append(dict(case=m.case, C_in=m.C_in, PL_multistart=m.PL, PL_continuation=c.PL, PL_gap=gap,
                         PL_rel_gap=gap / m.PL if m.PL else float("nan"), k_gap=kgap,
                         same_branch=both and kgap <= jump_rtol, PL_met=both and abs(gap) <= PL_ATOL,
                         status_multistart=m.status, status_continuation=c.status,
                         k_d_multistart=m.k_d, k_d_continuation=c.k_d))
    return rows


def strategy_compare(args, model) -> int:
    """The ``--strategy-compare`` run: both strategies per category, then the comparison."""
    from ocp.continuation.optima import CollocationStepper, follow_category
    from studies.category import CONTINUATION_OPTIONS

    cats = [args.category] if args.category else ["A", "B"]
    c_ins = args.c_in or list(paper.TABLE_IV_C_IN)
    print(f"categories {' '.join(cats)}, C_in {' '.join(f'{c:g}' for c in c_ins)}, min_lift {args.min_lift:g}, "
          f"workers {args.workers}, {'quick' if args.quick else 'full'} settings, BLAS threads "
          f"{os.environ.get('OPENBLAS_NUM_THREADS')}; load average at start "
          f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}", flush=True)
    if args.workers != 1:
        print("  (workers > 1: Ipopt solves in the worker processes are not counted)")
    summary = []
    for cat in cats:
        options = stiffness_options(args.quick, args.workers, "")
        StiffnessOptimizer(cat, model, options, min_lift=args.min_lift, **paper.problem_args(cat)).close()  # warm cache
        cases = paper.case_names(cat, c_ins)
        runs = {}
        for strategy in ("multistart", "continuation"):
            opt = StiffnessOptimizer(cat, model, options, min_lift=args.min_lift, **paper.problem_args(cat))
            try:
                with IpoptCount() as count:
                    tic = time.perf_counter()
                    if strategy == "multistart":
                        results, recorded = optimize_category(opt, c_ins, cases=cases), None
                    else:
                        cont = follow_category(CollocationStepper(opt), c_ins, cases=cases,
                                               options=CONTINUATION_OPTIONS)
                        results, recorded = list(cont.results), cont
                    wall = time.perf_counter() - tic
            finally:
                opt.close()
            runs[strategy] = dict(results=results, wall=wall, build=opt.build_s, solves=count.n, cont=recorded)
            print(f"category {cat} {strategy}: build {opt.build_s:.2f} s, run {wall:.2f} s, {count.n} Ipopt solves",
                  flush=True)
        ms, co = runs["multistart"], runs["continuation"]
        cont = co["cont"]
        rows = strategy_rows(ms["results"], co["results"], CONTINUATION_OPTIONS.jump_rtol)
        print(f"\nCategory {cat}: per C_in (PL of the reported rows [s/m]; gap = continuation - multi-start; "
              f"k gap: largest relative stiffness difference):\n")
        print("| case | C_in | PL multi-start | PL continuation | gap | rel. gap | k gap | k_d multi-start | "
              "k_d continuation | same branch | PL within 1e-4 | status (ms / cont) |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['case']} | {r['C_in']:g} | {r['PL_multistart']:.7f} | {r['PL_continuation']:.7f} | "
                  f"{r['PL_gap']:+.2e} | {r['PL_rel_gap']:+.2e} | {r['k_gap']:.2e} | {r['k_d_multistart']:.5g} | "
                  f"{r['k_d_continuation']:.5g} | {'yes' if r['same_branch'] else 'NO'} | "
                  f"{'yes' if r['PL_met'] else 'NO'} | {r['status_multistart'][:30]} / "
                  f"{r['status_continuation'][:30]} |")
        print(f"\ncontinuation: {len(cont.branches)} branch(es), {len(cont.branches) + len(cont.failed_seeds)} "
              f"multi-start(s), {cont.ipopt_solves} Ipopt solves in its records (seeds and steps; the rest of the "
              f"{co['solves']} counted is the refinement)")
        for b in cont.branches:
            lo, hi = b.c_range
            print(f"  branch {b.name}: C_in {lo:.6g}..{hi:.6g}, {len(b.points)} points, {len(b.trials)} trials, "
                  f"{b.ipopt_solves} solves; " + "; ".join(str(e) for e in b.ends))
        for x in cont.crossings:
            print(f"  crossing: {x}")
        ratio = ms["solves"] / co["solves"] if co["solves"] else float("nan")
        t_ms, t_co = ms["build"] + ms["wall"], co["build"] + co["wall"]
        print(f"\n| category {cat} | multi-start | continuation | ratio ms / cont |")
        print("|---|---|---|---|")
        print(f"| Ipopt solves | {ms['solves']} | {co['solves']} | {ratio:.2f} |")
        print(f"| run wall [s] | {ms['wall']:.2f} | {co['wall']:.2f} | {ms['wall'] / co['wall']:.2f} |")
        print(f"| build wall [s] | {ms['build']:.2f} | {co['build']:.2f} | |")
        print(f"| study (build + run) [s] | {t_ms:.2f} | {t_co:.2f} | {t_ms / t_co:.2f} |\n", flush=True)
        summary.append(dict(cat=cat, rows=rows, ratio=ratio, study_s=t_co, n=len(c_ins)))
    print(f"load average at end {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print("\nTargets:")
    for s_ in summary:
        pl_ok = all(r["PL_met"] and r["same_branch"] for r in s_["rows"])
        bad = [r["case"] for r in s_["rows"] if not (r["PL_met"] and r["same_branch"])]
        print(f"  category {s_['cat']}: PL within {PL_ATOL:g} on the same branch at every C_in: "
              f"{'met' if pl_ok else 'NOT met (' + ', '.join(bad) + ')'}; Ipopt solves ratio {s_['ratio']:.2f} "
              f"(target >= {SOLVE_RATIO:g}): {'met' if s_['ratio'] >= SOLVE_RATIO else 'NOT met'}")
        if s_["cat"] == "B":
            print(f"  category B study by continuation ({s_['n']} C_in, build + run): {s_['study_s']:.2f} s "
                  f"(target <= {STUDY_TARGET_S:g} s on 2 cores, warm cache): "
                  f"{'met' if s_['study_s'] <= STUDY_TARGET_S else 'NOT met'}")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before-after", action="store_true",
                    help="one optimization per C_in before and after the speed-ups (default category A, C_in 17 21 27)")
    ap.add_argument("--repeat", type=int, default=2, help="--before-after: runs per mode and C_in")
    ap.add_argument("--strategy-compare", action="store_true",
                    help="categories A and B (or --category) by multi-start and by continuation, in one run")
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
    if args.strategy_compare:
        return strategy_compare(args, build_model())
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
