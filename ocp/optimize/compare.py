"""Head to head of two stiffness optimizers on the same problems: collocation vs GA + Nelder-Mead.

:func:`comparison_rows` pairs the :class:`~ocp.optimize.problem.OptimumResult` lists of the two methods
by category and C_in and gives one row per method and C_in (``methods.csv``): PL, L, status, the
work done (:func:`work`), the wall time, and, repeated on both rows of a pair, the ratio of wall
times (baseline / collocation) and the differences collocation - baseline.

What is compared (``compared`` column)
    * both feasible ("ok"): PL, the target being PL_collocation >= PL_baseline
      (1 - ``pl_rtol``) at ``wall_ratio >= min_speedup``;
    * both infeasible (L >= min_lift unattainable): the best attainable L of each (the
      collocation optimizer reports its max-L point, the baseline its least-violating point,
      which for a lift violation alone is its highest L), with the same tolerance and speed-up;
    * anything else (one failed, one feasible and the other not): nothing, ``target_met`` False.

Two wall-time ratios: ``wall_ratio`` divides by collocation's whole wall time, which includes
the verification of its optimum (Floquet stability, a 40-wingbeat CVODES transient, Fourier
analysis); ``optimize_ratio`` divides by the part spent finding the optimum only (the
baseline verifies nothing, all its time is optimizing). ``target_met`` is judged with the
first, ``target_met_optimize`` with the second. The target's numbers (``pl_rtol``,
``min_speedup``) are the caller's: this module judges any target and sets none.

The baseline's PL is that of its 40-wingbeat transient; the collocation's PL is the periodic
orbit's, its transient check in ``PL_transient`` (the like-for-like number).
"""
from __future__ import annotations

import math

from ocp.optimize.problem import OptimumResult
from ocp.status import Status

COLLOCATION, BASELINE = "collocation", "ga-nm"
METHODS_COLUMNS = ("case", "category", "C_in", "method", "status", "PL", "L", "PL_transient", "L_transient",
                   "k_s", "k_r", "k_d", "n_evaluations", "evaluation_unit", "n_solves", "wall_s", "nlp_s",
                   "optimize_s", "check_s", "wall_ratio", "optimize_ratio", "PL_diff", "PL_diff_percent", "L_diff",
                   "L_diff_percent", "compared", "target_met", "target_met_optimize")
"""Columns of ``methods.csv``; wall_ratio = wall_s(ga-nm) / wall_s(collocation), *_diff = collocation - ga-nm;
nlp_s is the collocation's time inside Ipopt summed over its starts (with ``workers > 1`` the
starts overlap, so it can exceed optimize_s);
optimize_s / check_s split wall_s into finding the optimum and verifying it (:func:`time_split`);
optimize_ratio = wall_s(ga-nm) / optimize_s(collocation), the optimizers alone; target_met uses
wall_ratio (checks included), target_met_optimize the same PL rule with optimize_ratio."""
EVALUATION_UNITS = {COLLOCATION: "NLP iterations", BASELINE: "model evaluations"}


def nlp_iterations(res: OptimumResult) -> int:
    """Ipopt iterations summed over every start of a collocation result (0 when it has none).

    Counts the attempts kept in ``extra["attempts"]`` and the backward-continuation attempts
    that did not improve it (``extra["backward_iterations"]``, see ``ocp.optimize.stiffness``).
    """
    attempts = res.extra.get("attempts") or ()
    return int(sum(a.result.iterations for a in attempts) + res.extra.get("backward_iterations", 0))


def nlp_seconds(res: OptimumResult) -> float:
    """Wall time inside Ipopt summed over a collocation result's kept starts [s] (nan for the baseline).

    Starts run side by side (``StiffnessOptions.workers > 1``) overlap: the sum is the work,
    not the elapsed time.
    """
    if res.method != COLLOCATION:
        return math.nan
    return float(sum(a.result.solve_s for a in res.extra.get("attempts") or () if math.isfinite(a.result.solve_s)))


def time_split(res: OptimumResult) -> tuple[float, float]:
    """(optimize_s, check_s) [s]: the wall time spent finding the optimum and verifying it.

    Collocation: ``extra["optimize_s"]`` (scan, start guesses, Ipopt) and ``extra["check_s"]``
    (Floquet, transient, Fourier analysis), see ``ocp.optimize.stiffness``; nan when the result does
    not carry them. Baseline: its whole ``solve_s`` is optimizing (it runs no verification of
    its optimum), check_s = 0.
    """
    if res.method != COLLOCATION:
        return float(res.solve_s), 0.0
    return float(res.extra.get("optimize_s", math.nan)), float(res.extra.get("check_s", math.nan))


def work(res: OptimumResult) -> tuple[int, int]:
    """(n_evaluations, n_solves): model evaluations of the baseline, or NLP iterations and NLP
    solves (starts) of the collocation optimizer."""
    if res.method == COLLOCATION:
        return nlp_iterations(res), len(res.extra.get("attempts") or ())
    return int(res.n_evaluations), 1


def _key(res: OptimumResult) -> tuple:
    return res.category, round(float(res.C_in), 9)


def _relative(a: float, b: float) -> float:
    return (a - b) / abs(b) if math.isfinite(a) and math.isfinite(b) and b != 0 else math.nan


def pair_verdict(coll: OptimumResult | None, base: OptimumResult | None, pl_rtol: float,
                 min_speedup: float) -> dict:
    """wall_ratio, the differences, what was compared and whether the target is met, for one pair
    (``pl_rtol``, ``min_speedup``: as in :func:`comparison_rows`)."""
    nan = math.nan
    out = dict(wall_ratio=nan, optimize_ratio=nan, PL_diff=nan, PL_diff_percent=nan, L_diff=nan,
               L_diff_percent=nan, compared="none", target_met=False, target_met_optimize=False)
    if coll is None or base is None:
        out["compared"] = "none (one method missing)"
        return out
    if coll.solve_s > 0 and math.isfinite(coll.solve_s):
        out["wall_ratio"] = base.solve_s / coll.solve_s
    opt_s = time_split(coll)[0]
    if opt_s > 0 and math.isfinite(opt_s):
        out["optimize_ratio"] = base.solve_s / opt_s
    out.update(PL_diff=coll.PL - base.PL, PL_diff_percent=100 * _relative(coll.PL, base.PL),
               L_diff=coll.L - base.L, L_diff_percent=100 * _relative(coll.L, base.L))
    fast = math.isfinite(out["wall_ratio"]) and out["wall_ratio"] >= min_speedup
    fast_opt = math.isfinite(out["optimize_ratio"]) and out["optimize_ratio"] >= min_speedup
    good = None
    if coll.status == "ok" and base.status == "ok":
        out["compared"] = "PL"
        good = _relative(coll.PL, base.PL) >= -pl_rtol
    elif Status.parse(coll.status) is Status.INFEASIBLE and Status.parse(base.status) is Status.INFEASIBLE:
        out["compared"] = "best L (both infeasible)"
        good = _relative(coll.L, base.L) >= -pl_rtol
    if good is not None:
        out["target_met"] = bool(fast and good)
        out["target_met_optimize"] = bool(fast_opt and good)
    else:
        out["compared"] = f"none (collocation {coll.status!r}, ga-nm {base.status!r})"
    return out


def comparison_rows(collocation: list[OptimumResult], baseline: list[OptimumResult], pl_rtol: float,
                    min_speedup: float) -> list[dict]:
    """Rows of ``methods.csv`` (METHODS_COLUMNS): per (category, C_in), the collocation row then the
    baseline row, sorted by category and C_in; a C_in present for one method only gets its row
    alone with nan comparisons.

    Parameters
    ----------
    collocation, baseline : list of OptimumResult
        Results of ``ocp.optimize.stiffness`` (method "collocation") and ``ocp.optimize.baseline`` ("ga-nm").
    pl_rtol : float
        Relative PL (or best-L) shortfall of collocation still meeting the target [-].
    min_speedup : float
        Wall-time ratio baseline / collocation needed to meet the target [-].
    """
    for res, m in [(r, COLLOCATION) for r in collocation] + [(r, BASELINE) for r in baseline]:
        if res.method != m:
            raise ValueError(f"{res.case}: expected method {m!r}, got {res.method!r} (collocation results first, "
                             "then the baseline's)")
    coll = {_key(r): r for r in collocation}
    base = {_key(r): r for r in baseline}
    if len(coll) != len(collocation) or len(base) != len(baseline):
        raise ValueError("each method may have one result per category and C_in")
    rows = []
    for key in sorted(set(coll) | set(base)):
        c, b = coll.get(key), base.get(key)
        verdict = pair_verdict(c, b, pl_rtol, min_speedup)
        for res in (c, b):
            if res is None:
                continue
            n_eval, n_solves = work(res)
            opt_s, check_s = time_split(res)
            rows.append(dict(case=res.case, category=res.category, C_in=float(res.C_in), method=res.method,
                             status=res.status, PL=res.PL, L=res.L, PL_transient=res.PL_transient,
                             L_transient=res.L_transient, k_s=res.k_s, k_r=res.k_r, k_d=res.k_d,
                             n_evaluations=n_eval, evaluation_unit=EVALUATION_UNITS[res.method],
                             n_solves=n_solves, wall_s=res.solve_s, nlp_s=nlp_seconds(res), optimize_s=opt_s,
                             check_s=check_s, **verdict))
    return rows


def baseline_curve(res: OptimumResult) -> dict:
    """The baseline's best-so-far curve as arrays: wall_s [s], n_evaluations, PL [s/m], L, feasible.

    The last incumbent is carried to the end of the run (``res.solve_s``) so the curve spans
    the whole wall time.
    """
    import numpy as np
    h = list(res.history)
    if h and math.isfinite(res.solve_s) and res.solve_s > h[-1][0]:
        h.append((res.solve_s, res.n_evaluations, *h[-1][2:]))
    cols = list(zip(*h)) if h else [(), (), (), (), ()]
    return dict(wall_s=np.array(cols[0], float), n_evaluations=np.array(cols[1], int),
                PL=np.array(cols[2], float), L=np.array(cols[3], float), feasible=np.array(cols[4], bool))


def summary_text(rows: list[dict], pl_rtol: float, min_speedup: float) -> str:
    """One paragraph comparing the methods over the rows of :func:`comparison_rows` (made with the
    same ``pl_rtol`` and ``min_speedup``, which the text quotes)."""
    pairs = {}
    for r in rows:
        pairs.setdefault((r["category"], r["C_in"]), {})[r["method"]] = r
    both = [p for p in pairs.values() if COLLOCATION in p and BASELINE in p]
    if not both:
        return "No C_in was solved by both methods: nothing to compare."
    f = (lambda v, p=4: "nan" if not math.isfinite(v) else f"{v:.{p}g}")
    ratios = [p[COLLOCATION]["wall_ratio"] for p in both]
    fin = [x for x in ratios if math.isfinite(x)]
    pl = [p for p in both if p[COLLOCATION]["compared"] == "PL"]
    lo = [p for p in both if p[COLLOCATION]["compared"].startswith("best L")]
    met = sum(bool(p[COLLOCATION]["target_met"]) for p in both)
    met_opt = sum(bool(p[COLLOCATION]["target_met_optimize"]) for p in both)
    opt_fin = [x for x in (p[COLLOCATION]["optimize_ratio"] for p in both) if math.isfinite(x)]
    wall = {m: sum(p[m]["wall_s"] for p in both) for m in (COLLOCATION, BASELINE)}
    n_eval = {m: sum(p[m]["n_evaluations"] for p in both) for m in (COLLOCATION, BASELINE)}
    text = [f"Collocation vs GA + Nelder-Mead on {len(both)} C_in: total wall time {f(wall[COLLOCATION], 3)} s "
            f"({n_eval[COLLOCATION]} NLP iterations) vs {f(wall[BASELINE], 3)} s ({n_eval[BASELINE]} model "
            f"evaluations); wall-time ratio ga-nm/collocation {f(min(fin), 3) if fin else 'nan'}"
            f"..{f(max(fin), 3) if fin else 'nan'}x (target >= {min_speedup:g}x), collocation's checks of its "
            f"optimum included; the optimizers alone (without those checks, which the baseline does not run) "
            f"{f(min(opt_fin), 3) if opt_fin else 'nan'}..{f(max(opt_fin), 3) if opt_fin else 'nan'}x."]
    if pl:
        d = [p[COLLOCATION]["PL_diff_percent"] for p in pl]
        text.append(f"Where both are feasible ({len(pl)} C_in) PL collocation - ga-nm = "
                    + ", ".join(f"{p[COLLOCATION]['case']} {d_:+.2f} %" for p, d_ in zip(pl, d))
                    + f" (target >= {-100 * pl_rtol:g} %).")
        worse = [p[COLLOCATION]["case"] for p, d_ in zip(pl, d) if d_ < -100 * pl_rtol]
        if worse:
            text.append("The baseline found a better optimum at " + ", ".join(worse) + ".")
    if lo:
        text.append(f"Where L >= min_lift is infeasible for both ({len(lo)} C_in) the best attainable L differs by "
                    + ", ".join(f"{p[COLLOCATION]['case']} {p[COLLOCATION]['L_diff_percent']:+.2f} %" for p in lo)
                    + " (collocation - ga-nm).")
    rest = len(both) - len(pl) - len(lo)
    if rest:
        text.append(f"{rest} C_in not comparable (one method failed or only one feasible).")
    text.append(f"Target (collocation at least as good to {100 * pl_rtol:g} % and >= {min_speedup:g}x faster) "
                f"met at {met}/{len(both)} C_in with the checks in collocation's time, at {met_opt}/{len(both)} "
                f"for the optimizers alone.")
    return " ".join(text)
