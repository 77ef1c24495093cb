"""Speed of the Figure 4 sweep against a plain scipy baseline, measured in one run.

    python benchmarks/bench_sweep.py [--quick] [--workers N] [--subset N]

Prints, over a subset of the paper's 1000-case grid (default 20 cases spread over it):
the per-case time of ``scipy.integrate.solve_ivp(method="RK45", rtol=1e-6, atol=1e-8)`` on
the same model (the CasADi ODE wrapped as a numpy function), the per-case time of each lever
of ours (CVODES BDF/Adams/functional, looser tolerance, RK4 on CasADi's virtual machine,
RK4 compiled, case by case and batched: ``SweepSimulator.run_many``), each one's L and PL
error against CVODES at rtol = atol = 1e-10, the baseline/ours ratios, and the wall time of
the full 1000-case map with local worker processes (1 and N; with --quick, 100 cases
extrapolated to 1000, said so), whose rows (batched, as the sweep runs them) are compared
with the same cases run one by one (``case_row``).
Targets: full map <= 5 s wall on 2 cores; its rows equal to the case-by-case rows; >= 100x
faster per case than the baseline; L, PL within 1 % of the baseline.
"""
from __future__ import annotations

import os

# every case does a small least-squares fit; a multithreaded BLAS spinning on a shared,
# loaded machine slows it ~10x and would be measured instead of the integrators
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

from dynamics import build_model  # noqa: E402

from ocp import ShootingOptions, Simulator  # noqa: E402
from studies import paper  # noqa: E402
from ocp.parallel.grid import RESULT_COLUMNS  # noqa: E402
from ocp.parallel.store import SweepStore  # noqa: E402
from ocp.parallel.sweep import case_row, run_sweep  # noqa: E402
from ocp.parallel.workers import default_workers  # noqa: E402
from ocp.simulate.rk4 import SweepOptions, SweepSimulator  # noqa: E402


def baseline_case(model, key, shooting: ShootingOptions) -> dict:
    """One case by solve_ivp RK45 on ``[xdot; lift, power, aero_power]`` from model.ode."""
    k_r, k_d, k_s, C_in = key
    p = np.array([k_s, k_r, k_d, C_in])
    none = ca.DM(0, 1)

    def fun(t, y):
        out = model.ode(t, y[:6], none, p, none)
        return np.concatenate([np.asarray(out[0]).ravel(), np.asarray(out[2]).ravel()])

    n, avg = shooting.n_wingbeats, shooting.n_average
    t_eval = np.linspace(0, n, n * shooting.samples_per_wingbeat + 1)
    tic = time.perf_counter()
    sol = solve_ivp(fun, (0, n), np.zeros(9), method="RK45", rtol=1e-6, atol=1e-8, t_eval=t_eval)
    wall = time.perf_counter() - tic
    i0 = (n - avg) * shooting.samples_per_wingbeat
    lift, power = ((sol.y[k, -1] - sol.y[k, i0]) / avg for k in (6, 7))
    return {"L": shooting.analysis.lift_wings * lift / model.morphology.weight, "PL": lift / power,
            "time": wall, "ok": sol.status == 0, "nfev": sol.nfev}


def time_simulator(sim, keys) -> tuple[float, list]:
    sim.run(33.92, 8, 1410, 21)  # warm-up: first-call allocations
    out = []
    tic = time.perf_counter()
    for k_r, k_d, k_s, C_in in keys:
        out.append(sim.run(k_s, k_r, k_d, C_in))
    return (time.perf_counter() - tic) / len(keys), out


def time_batched(sim, keys) -> tuple[float, list]:
    sim.run_many([(33.92, 8, 1410, 21)])  # warm-up: builds the batch function
    tic = time.perf_counter()
    out = sim.run_many([(k_s, k_r, k_d, C_in) for k_r, k_d, k_s, C_in in keys])
    return (time.perf_counter() - tic) / len(keys), out


def rel_err(results, ref, attr) -> float:
    """Largest relative error over the cases where both succeeded (a failed case has no numbers)."""
    errs = [abs(getattr(r, attr) / getattr(q, attr) - 1) for r, q in zip(results, ref) if r.success and q.success]
    return max(errs) if errs else float("nan")


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python benchmarks/bench_sweep.py", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="4-case baseline, 100-case map extrapolated")
    ap.add_argument("--workers", type=int, default=min(2, default_workers()))
    ap.add_argument("--subset", type=int, default=None, help="cases of the subset (default 20, --quick 4)")
    args = ap.parse_args(argv)
    n_sub = args.subset or (4 if args.quick else 20)
    model = build_model()
    shooting = ShootingOptions()  # 40 wingbeats, last 10 averaged, 100 samples per wingbeat
    if shooting.analysis.power_loading != "ratio_of_means":
        raise SystemExit("the baseline computes PL as a ratio of means; run with the default analysis")
    grid = paper.figure4_grid()
    cases = grid.cases()
    subset = [cases[i] for i in np.linspace(0, len(cases) - 1, n_sub).round().astype(int)]
    print(f"subset: {n_sub} cases of the paper grid (k_r, k_d): " + " ".join(f"({a:g},{b:g})" for a, b, _, _ in subset))
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at start\n")

    ref_sim = Simulator(model, ShootingOptions(rtol=1e-10, atol=1e-10))
    ref = [ref_sim.run(k_s, k_r, k_d, C_in) for k_r, k_d, k_s, C_in in subset]

    base = [baseline_case(model, k, shooting) for k in subset]
    t_base = float(np.mean([b["time"] for b in base]))
    both = [(b, r) for b, r in zip(base, ref) if r.success and b["ok"]]
    e_base_L = max((abs(b["L"] / r.L - 1) for b, r in both), default=float("nan"))
    e_base_PL = max((abs(b["PL"] / r.PL - 1) for b, r in both), default=float("nan"))
    print(f"baseline solve_ivp RK45 rtol=1e-6 atol=1e-8: {1e3 * t_base:.1f} ms/case "
          f"(mean {np.mean([b['nfev'] for b in base]):.0f} rhs evaluations); vs CVODES 1e-10: "
          f"L {e_base_L:.1e}, PL {e_base_PL:.1e}\n")

    tight = dict(rtol=1e-8, atol=1e-8)
    loose = dict(rtol=1e-6, atol=1e-8)
    levers = [
        ("CVODES BDF 1e-8 (ocp.Simulator default)", SweepOptions(scheme="cvodes", shooting=ShootingOptions(**tight))),
        ("CVODES Adams/Newton 1e-8", SweepOptions(scheme="cvodes", linear_multistep_method="adams",
                                                  shooting=ShootingOptions(**tight))),
        ("CVODES Adams/functional 1e-8", SweepOptions(scheme="cvodes", linear_multistep_method="adams",
                                                      nonlinear_solver_iteration="functional",
                                                      shooting=ShootingOptions(**tight))),
        ("CVODES BDF rtol 1e-6", SweepOptions(scheme="cvodes", shooting=ShootingOptions(**loose))),
        ("CVODES Adams/functional rtol 1e-6", SweepOptions(scheme="cvodes", linear_multistep_method="adams",
                                                           nonlinear_solver_iteration="functional",
                                                           shooting=ShootingOptions(**loose))),
        ("RK4 h=1/100, CasADi VM", SweepOptions(compile="never")),
        ("RK4 h=1/200, compiled", SweepOptions(steps_per_sample=2)),
        ("RK4 h=1/100, compiled, case by case", SweepOptions()),
        ("RK4 h=1/100, compiled, batched (sweep default)", SweepOptions()),
    ]
    print(f"{'lever (in this process, one core)':42s} {'ms/case':>8s} {'x base':>7s} {'err L':>8s} {'err PL':>8s}"
          "   (errors: max relative vs CVODES 1e-10)")
    ours = None
    for name, opts in levers:
        with tempfile.TemporaryDirectory() as cache:
            tic = time.perf_counter()
            sim = SweepSimulator(model, replace(opts, cache_dir=cache))
            build = time.perf_counter() - tic
            t, res = (time_batched if "batched" in name else time_simulator)(sim, subset)
        extra = f"   (build incl. compile {build:.2f} s)" if sim.compiled else ""
        print(f"{name:42s} {1e3 * t:8.2f} {t_base / t:7.0f} {rel_err(res, ref, 'L'):8.1e} "
              f"{rel_err(res, ref, 'PL'):8.1e}{extra}")
        ours = (t, res)
    t_ours, res_ours = ours
    pairs = [(r, b) for r, b in zip(res_ours, base) if r.success and b["ok"]]
    agree_L = max((abs(r.L / b["L"] - 1) for r, b in pairs), default=float("nan"))
    agree_PL = max((abs(r.PL / b["PL"] - 1) for r, b in pairs), default=float("nan"))
    print(f"({len(pairs)} of the {len(base)} subset cases succeed in both; a case out of the model's range has no L)")
    ok = agree_L < 0.01 and agree_PL < 0.01
    print(f"\nsweep default vs baseline on the subset: L within {100 * agree_L:.3f} %, PL within "
          f"{100 * agree_PL:.3f} % -> {'PASS' if ok else 'FAIL'} (target 1 %)")
    print(f"per case, one core: baseline {1e3 * t_base:.1f} ms / ours {1e3 * t_ours:.2f} ms = "
          f"{t_base / t_ours:.0f}x (target >= 100x)\n")

    full = cases if not args.quick else [cases[i] for i in np.linspace(0, len(cases) - 1, 100).round().astype(int)]
    walls, maps = {}, {}
    for w in sorted({1, args.workers}):
        with tempfile.TemporaryDirectory() as tmp:
            rep = run_sweep(full, Path(tmp) / "sweep.csv", SweepOptions(), workers=w, progress=False)
            assert rep.complete, rep
            maps[w] = SweepStore(Path(tmp) / "sweep.csv").rows(full)
            if args.quick:
                # start-up (spawning workers, building their simulators) is paid once, not per case
                start = run_sweep(full[:w], Path(tmp) / "startup.csv", SweepOptions(), workers=w,
                                  progress=False).wall_time
                walls[w] = start + (rep.wall_time - start) * len(cases) / len(full)
                tag = (f"EXTRAPOLATED: {rep.wall_time:.2f} s for 100 cases, of which {start:.2f} s start-up, "
                       f"the rest x 10")
            else:
                walls[w] = rep.wall_time
                tag = "measured"
        print(f"full 1000-case map, {w} worker process{'es' if w > 1 else ''}: {walls[w]:.1f} s wall ({tag}; "
              f"{1e3 * walls[w] / len(cases):.1f} ms/case wall, {t_base * len(cases) / walls[w]:.0f}x the "
              f"baseline's serial per-case time)")
    w = args.workers
    print(f"\ntarget full map <= 5 s on 2 cores: {walls[w]:.1f} s with {w} workers -> "
          f"{'PASS' if walls[w] <= 5 else 'FAIL'}; processes lever: {walls[1] / walls[w]:.2f}x from 1 to {w}")
    one = SweepSimulator(model, SweepOptions())
    tic = time.perf_counter()
    single = [case_row(one, k) for k in full]
    t_single = time.perf_counter() - tic
    same = differ = 0
    worst = 0.0
    for a, b in zip(maps[w], single):
        if a["status"] != b["status"]:
            differ += 1
            continue
        for c in RESULT_COLUMNS:
            x, y = float(a[c]), float(b[c])
            if not (x == y or (np.isnan(x) and np.isnan(y))):
                worst = max(worst, abs(x - y) / max(abs(y), 1e-300))
        same += 1
    print(f"map rows (batched, {w} workers) vs the same {len(full)} cases one by one in this process "
          f"({t_single:.1f} s): {same} same status, {differ} different; largest relative difference of a "
          f"number {worst:.1e} -> {'PASS' if differ == 0 and worst <= 1e-12 else 'FAIL'} (target: equal, 1e-12)")
    print(f"load average {os.getloadavg()[0]:.2f} at end (the machine is shared: times include others' load)")


if __name__ == "__main__":
    main()
