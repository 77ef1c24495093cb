"""The smallest C_in at which the best attainable lift reaches a target, by max-L continuation.

:func:`lift_threshold` walks C_in from a start (each max-L solve of the optimizer warm-started
from the last) until max L crosses the target, then shrinks the bracket by
:func:`shrink_bracket`. It uses only the optimizer's start runner
(:meth:`ocp.optimize.stiffness.StiffnessOptimizer.run_starts`), its first start and its options.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ocp.optimize.problem import OptimumResult, driven_c_in
from ocp.optimize.starts import Start
from ocp.periodic.problem import PeriodicResult

if TYPE_CHECKING:
    from ocp.optimize.stiffness import StiffnessOptimizer


@dataclass(frozen=True)
class ThresholdResult:
    """Smallest C_in at which the best attainable L reaches ``target``.

    Attributes
    ----------
    C_in : float
        Upper end of the final bracket [-] (max L >= target there); nan if not found.
    bracket : (float, float)
        C_in below (max L < target) and above.
    target : float
        The lift-to-weight ratio sought.
    path : tuple of (C_in, max L, status)
        Every max-L solve of the continuation, in order.
    status : str
        "ok", or why no threshold was found.
    k_s, k_r, k_d : float
        Stiffnesses of the max-L point at ``C_in``.
    """

    C_in: float
    bracket: tuple
    target: float
    path: tuple
    status: str
    k_s: float = math.nan
    k_r: float = math.nan
    k_d: float = math.nan


def lift_threshold(optimizer: StiffnessOptimizer, C_start: float, target: float | None = None,
                   start: OptimumResult | None = None, progress=None) -> ThresholdResult:
    """Smallest C_in with max L >= ``target`` (default ``optimizer.min_lift``), by max-L continuation.

    C_in grows by ``threshold_growth`` from ``C_start`` (each max-L solve warm-started
    from the previous one) until max L >= target (or shrinks until max L < target when
    it is reached at ``C_start``), then the bracket is shrunk down to ``threshold_rtol`` by
    regula falsi (Illinois variant, with a bisection where it stalls); every solve continues
    from the bracket's ends (and from the cold first start when max L would fall below a
    smaller C_in's). Max L is a local optimum from these starts: the threshold is an upper
    bound on the true one.

    Raises
    ------
    ValueError
        ``C_start`` is not a finite number > 0 (C_in = 0 would never grow).
    """
    C_start = driven_c_in(C_start, "C_start")  # from C_in <= 0 the growth would never leave it
    o = optimizer.options
    target = optimizer.min_lift if target is None else float(target)
    say = progress or (lambda line: None)
    path = []
    prev = start.extra.get("max_L_result") if start is not None else None

    def solve(C, *warms):
        # continue from every neighbour; max L should not fall as C_in grows, so a drop
        # below a smaller C_in's max L means a lost basin: then also try the cold first start
        warms = [w for w in warms if isinstance(w, PeriodicResult) and w.success]
        tries = [a.result for a in optimizer.run_starts([Start("max_L", {**w.params, "C_in": C}, w, "continuation")
                                                         for w in warms])]
        ok = [r for r in tries if r.success]
        floor = max((w.L for w in warms if w.params["C_in"] < C), default=-math.inf)
        if not ok or max(r.L for r in ok) < floor:
            first = Start("max_L", optimizer.starts.first_params(C), "shooting", optimizer.starts.first_name)
            tries += [a.result for a in optimizer.run_starts([first])]
            ok = [r for r in tries if r.success]
        return max(ok, key=lambda r: r.L) if ok else tries[-1]

    def probe(C, *warms, r=None, loud=True):
        # one point of the search (``r``: one already solved), on its path and, ``loud``, said
        r = solve(C, *warms) if r is None else r
        path.append((C, r.L, r.status))
        if loud:
            say(f"threshold: C_in = {C:.5g}: max L = {r.L:.4g} ({r.status})")
        return r

    C = float(C_start)
    if isinstance(prev, PeriodicResult) and prev.success and math.isclose(prev.params["C_in"], C):
        r = probe(C, r=prev)  # the optimizer's own max-L point at this C_in (re-solving may change basin)
    else:
        r = probe(C, prev)
    if not r.success:
        return ThresholdResult(math.nan, (math.nan, math.nan), target, tuple(path), f"failed at C_in = {C:g}")
    lo, lo_r, hi, hi_r = None, None, None, None
    if r.L >= target:
        hi, hi_r = C, r
    else:
        lo, lo_r = C, r
        while hi is None:
            C = C * o.threshold_growth
            if C > o.threshold_c_max:
                return ThresholdResult(math.nan, (lo, math.nan), target, tuple(path),
                                       f"max L < {target:g} up to C_in = {o.threshold_c_max:g}")
            r = probe(C, lo_r)
            if not r.success:
                return ThresholdResult(math.nan, (lo, math.nan), target, tuple(path), f"failed at C_in = {C:g}")
            if r.L >= target:
                hi, hi_r = C, r
            else:
                lo, lo_r = C, r
    while lo is None:
        # feasible at the start: walk down instead
        C = C / o.threshold_growth
        if C < o.threshold_c_min:
            return ThresholdResult(hi, (math.nan, hi), target, tuple(path),
                                   f"max L >= {target:g} down to C_in = {hi:g}",
                                   hi_r.params["k_s"], hi_r.params["k_r"], hi_r.params["k_d"])
        r = probe(C, hi_r)
        if not r.success:
            return ThresholdResult(math.nan, (math.nan, hi), target, tuple(path), f"failed at C_in = {C:g}")
        if r.L >= target:
            hi, hi_r = C, r
        else:
            lo, lo_r = C, r

    def evaluate(C, lo_r, hi_r):
        r = probe(C, lo_r, hi_r, loud=False)
        return (r.L - target if r.success else None), r

    lo, hi, lo_r, hi_r = shrink_bracket(evaluate, lo, hi, lo_r.L - target, hi_r.L - target, o.threshold_rtol,
                                        lo_r, hi_r)
    say(f"threshold: max L = {target:g} between C_in = {lo:.5g} and {hi:.5g}")
    return ThresholdResult(hi, (lo, hi), target, tuple(path), "ok",
                           hi_r.params["k_s"], hi_r.params["k_r"], hi_r.params["k_d"])


def shrink_bracket(f, lo: float, hi: float, f_lo: float, f_hi: float, rtol: float, lo_data=None, hi_data=None):
    """The bracket ``lo < hi`` of a sign change of ``f`` (``f_lo < 0 <= f_hi``) shrunk until
    ``hi - lo <= rtol * hi``.

    By the Illinois variant of regula falsi: a smooth ``f`` (max L against C_in, nearly linear
    over a bracket) needs a few evaluations where bisection needs ``log2(width / (rtol hi))``.
    Each point is kept ``rtol hi / 2`` from both ends, so that a point next to the root closes
    the bracket from its other side (Brent's rule); a bisection is taken whenever the bracket did
    not halve over three evaluations (a jump of ``f`` is then found as bisection would find it).

    Parameters
    ----------
    f : callable
        ``f(x, lo_data, hi_data) -> (value, data)``: ``value`` None when the evaluation failed
        (the bracket found so far is returned), ``data`` what the point carries (the solve that
        warm-starts the next ones).

    Returns
    -------
    lo, hi, lo_data, hi_data
    """
    if not (lo < hi and f_lo < 0 <= f_hi):
        raise ValueError(f"shrink_bracket needs lo < hi with f(lo) < 0 <= f(hi), got [{lo!r}, {hi!r}] with "
                         f"{f_lo!r}, {f_hi!r}")
    side, widths = 0, [hi - lo]
    while (hi - lo) > rtol * hi:
        x = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        step = 0.5 * rtol * hi
        x = min(max(x, lo + step), hi - step)
        if not lo < x < hi or (len(widths) > 3 and widths[-1] > 0.5 * widths[-4]):
            x = 0.5 * (lo + hi)
        value, data = f(x, lo_data, hi_data)
        if value is None:
            break
        if value >= 0:
            hi, f_hi, hi_data = x, value, data
            if side == 1:
                f_lo /= 2  # the end that stays has its value halved, so that both ends move
            side = 1
        else:
            lo, f_lo, lo_data = x, value, data
            if side == -1:
                f_hi /= 2
            side = -1
        widths.append(hi - lo)
    return lo, hi, lo_data, hi_data
