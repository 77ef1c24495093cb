"""JIT-compiled NLP functions against CasADi's virtual machine.

The collocation optimizer of category B at one C_in, built twice in this run: once with its
NLP functions evaluated by CasADi's virtual machine (the default), once generated as C and
compiled (``StiffnessOptions(jit=True)``, compiler flags ``-O1``). Both solve the same starts
with the checks and the refinement switched off (only the Ipopt phases differ). Printed: the
build time, Ipopt's time and iterations per start, and the optimum of each, with the ratios
VM / JIT. Run: ``python benchmarks/bench_jit.py [--c-in 21] [--category B]``.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from ocp.optimize.compare import nlp_seconds, work  # noqa: E402
from ocp.optimize.options import StiffnessOptions  # noqa: E402
from ocp.optimize.stiffness import StiffnessOptimizer  # noqa: E402
from studies import paper  # noqa: E402


def run(jit: bool, category: str, c_in: float) -> dict:
    opts = paper.r3_start(StiffnessOptions(jit=jit, refine="none"))
    tic = time.perf_counter()
    opt = StiffnessOptimizer(category, options=opts, **paper.problem_args(category))
    build = time.perf_counter() - tic
    problem = opt.problem(c_in)
    tic = time.perf_counter()
    res = opt.optimize(problem, check=False)
    wall = time.perf_counter() - tic
    opt.close()
    return dict(build_s=build, optimize_s=wall, nlp_s=nlp_seconds(res),
                iterations=work(res)[0], starts=work(res)[1], status=res.status, PL=res.PL, L=res.L,
                k=(res.k_s, res.k_r, res.k_d))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--c-in", type=float, default=21.0)
    ap.add_argument("--category", choices=("A", "B"), default="B")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)  # CasADi's jit writes its C and .so into the working folder
        vm = run(False, args.category, args.c_in)
        jit = run(True, args.category, args.c_in)
    print(f"category {args.category}, C_in = {args.c_in:g}, checks and refinement off, 2 NLPs (max L, max PL)")
    print(f"{'':6s} {'build [s]':>10s} {'optimize [s]':>13s} {'Ipopt [s]':>10s} {'iterations':>11s} {'starts':>7s}  optimum")
    for name, r in (("VM", vm), ("JIT", jit)):
        print(f"{name:6s} {r['build_s']:10.2f} {r['optimize_s']:13.2f} {r['nlp_s']:10.2f} {r['iterations']:11d} {r['starts']:7d}  "
              f"{r['status']}, PL {r['PL']:.6g}, L {r['L']:.6g}, k {tuple(round(v, 4) for v in r['k'])}")
    print(f"ratios VM / JIT: build {vm['build_s'] / jit['build_s']:.2f}x, optimize {vm['optimize_s'] / jit['optimize_s']:.2f}x, "
          f"Ipopt {vm['nlp_s'] / jit['nlp_s']:.2f}x; same optimum: PL differs by "
          f"{abs(vm['PL'] - jit['PL']) / abs(vm['PL']):.1e} (relative)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
