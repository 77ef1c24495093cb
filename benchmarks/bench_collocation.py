"""Benchmark: R3's periodic wingbeat by collocation versus the 40-wingbeat transient.

``python benchmarks/bench_collocation.py [--repeat N] [--intervals N] [--degree D]`` prints the
NLP build time, a cold collocation solve (harmonic guess, and shooting guess with its
transient included), warm-started re-solves (same coefficients; k_r + 1 %), and the
40-wingbeat transient that reaches the same L and PL, with ratios. Targets (2 cores):
cold < 0.5 s, warm < 0.15 s, build < 2 s. Times are medians of ``--repeat`` runs.
"""
from __future__ import annotations

import argparse
import statistics
import time

from dynamics import build_model
from ocp.periodic.collocation import Collocation
from ocp.periodic.problem import PeriodicProblem
from ocp.simulate.shooting import ShootingOptions, Simulator

R3 = dict(k_s=33.92, k_r=8.0, k_d=1410.0, C_in=21.0)


def timed(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        tic = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - tic)
    return statistics.median(times), out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--intervals", type=int, default=Collocation().n_intervals)
    ap.add_argument("--degree", type=int, default=Collocation().degree)
    args = ap.parse_args(argv)
    model = build_model()
    mesh = Collocation(n_intervals=args.intervals, degree=args.degree)
    tic = time.perf_counter()
    solver = PeriodicProblem(model).transcribe(mesh)
    build = time.perf_counter() - tic
    solver.solve(**R3, guess="harmonic")  # first call pays one-off setup (Ipopt, checker)
    cold, res = timed(lambda: solver.solve(**R3, guess="harmonic", check=False), args.repeat)
    cold_sh, _ = timed(lambda: solver.solve(**R3, guess="shooting", check=False), args.repeat)
    warm_same, w1 = timed(lambda: solver.solve(**R3, guess=res, check=False), args.repeat)
    moved = dict(R3, k_r=R3["k_r"] * 1.01)
    warm_kr, w2 = timed(lambda: solver.solve(**moved, guess=res, check=False), args.repeat)
    check, full = timed(lambda: solver.solve(**R3, guess=res, check=True), args.repeat)
    sim = Simulator(model, ShootingOptions(n_wingbeats=40))
    transient, tr = timed(lambda: sim.run(**R3), args.repeat)
    print(f"R3 periodic wingbeat, {mesh.describe()}; {solver.n_variables} variables, "
          f"{solver.n_constraints} constraints; medians of {args.repeat}")
    print(f"  NLP build                         {build:8.3f} s   (target < 2 s)")
    print(f"  cold solve, harmonic guess        {cold:8.3f} s   {res.iterations} it  (target < 0.5 s)  [{res.status}]")
    print(f"  cold solve, shooting guess        {cold_sh:8.3f} s   (its 40-wingbeat transient included)")
    print(f"  warm re-solve, same coefficients  {warm_same:8.3f} s   {w1.iterations} it  (target < 0.15 s)")
    print(f"  warm solve, k_r + 1 %             {warm_kr:8.3f} s   {w2.iterations} it  (target < 0.15 s)")
    print(f"  warm solve + CVODES check + Floquet {check:6.3f} s   residual {full.periodicity_residual:.1e}, "
          f"max |mu| {full.max_floquet_modulus:.4f}")
    print(f"  40-wingbeat transient (CVODES)    {transient:8.3f} s   (integration alone {tr.wall_time:.3f} s, "
          "the rest is its cycle analysis)")
    print(f"  L  collocation {res.L:.6f}  transient {tr.L:.6f}  diff {res.L / tr.L - 1:+.2e}")
    print(f"  PL collocation {res.PL:.6f}  transient {tr.PL:.6f}  diff {res.PL / tr.PL - 1:+.2e}")
    print(f"  ratios: transient / cold = {transient / cold:.2f}, transient / warm(k_r) = {transient / warm_kr:.2f}, "
          f"cold / warm(k_r) = {cold / warm_kr:.2f}, build / cold = {build / cold:.1f}")


if __name__ == "__main__":
    main()
