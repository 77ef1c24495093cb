"""A branch of periodic wingbeats in one parameter, its Floquet multipliers and bifurcations, each confirmed.

``python -m studies.continuation --param NAME --from A --to B [--fix NAME=V ...] [--start R3]
[--max-points N] [--quick] [--out DIR] [--reading NAME] [--set NAME=VALUE ...] [--insect NAME] [--force]``

Follows the periodic wingbeat (one wingbeat, the drive's period) from A to B in ``NAME`` (one of
the model's parameters: k_s, k_r, k_d, C_in) by pseudo-arclength continuation
(:mod:`ocp.continuation`), the other parameters at the Table II case of ``--start`` (default R3:
k_s = 33.92, k_r = 8, k_d = 1410, C_in = 21) changed by ``--fix``. The branch starts at the
case's own value of ``NAME`` when it lies strictly inside the range (and is followed both
ways), else at A; its first orbit comes from a 40-wingbeat transient from rest followed by
Newton on the period map (if that fails, from a collocation solve, ``ocp.periodic.problem``).
A range spanning a factor of 10 or more is continued in log. Every bifurcation (fold, branch
point, period doubling, torus) is located and confirmed by CVODES transients on both sides.

Writes ``branch.csv`` (one row per orbit, located bifurcations included, in branch order),
``bifurcations.csv``, ``branch.png`` (L and PL against the parameter: stable solid, unstable
dashed, bifurcations marked), ``run.json`` and ``fingerprint.json``. ``--quick`` takes steps up to
three times longer and stops after 25 points (default 400). Progress lines (one per orbit and per bifurcation) go to stdout.
"""
from __future__ import annotations

import math
import time

import pandas as pd

from ocp.continuation.arclength import ArclengthOptions
from ocp.continuation.confirm import ConfirmOptions
from ocp.continuation.follow import FollowOptions
from ocp.continuation.wing import WingContinuation, auto_log
from ocp.interrupt import deferred_interrupt
from studies import paper
from studies.atomic import write_csv
from studies.cli import C_IN_MAX, analysis_from_args, make_parser, run_main, spec_from_args
from studies.plots.continuation import plot_branch
from studies.records import prepare_out, write_run_record

STUDY = "continuation"
CASES = ("R1", "R2", "R3", "R4")
QUICK_POINTS = 25
MAX_POINTS = 400
PARAMETER_SPAN = 50.0
"""The parameter's share of the arclength over the whole range (weighted norm): its weight is
this over the range's length in the continuation coordinate, so that a branch without folds
takes at least PARAMETER_SPAN / max_step steps whatever the parameter's units."""
ARCLENGTH = dict(step=0.25, max_step=1.0, min_step=1e-6, tol=1e-8, floor_tol=1e-6, max_angle=0.2)
"""The continuation's step control and corrector (``ArclengthOptions``); a strongly unstable
wingbeat (multipliers of 100 and more near k_d = 65 at R3) has a shooting residual floor of
~1e-7, hence ``floor_tol``."""
QUICK_MAX_STEP = 3.0
"""``--quick``'s largest step (the full run's is ``ARCLENGTH["max_step"]``)."""
RTOL = 1e-10
"""CVODES tolerance of the continuation, the re-integration check and the transients."""
BRANCH_COLUMNS = ("point", "parameter", "value", "k_s", "k_r", "k_d", "C_in", "arclength", "L", "PL",
                  "stroke_amp_deg", "deviation_amp_deg", "rotation_amp_deg", "max_modulus", "n_unstable", "stable",
                  "label")
"""The first columns of branch.csv (then the multipliers' moduli, the test functions and the checks)."""
BIFURCATION_COLUMNS = ("kind", "parameter", "value", "k_s", "k_r", "k_d", "C_in", "L", "PL", "confirmed",
                       "stability_change", "critical_re", "critical_im", "critical_abs")
"""The first columns of bifurcations.csv."""


def build_parser():
    p = make_parser(STUDY, __doc__.splitlines()[0])
    p.add_argument("--param", required=True, metavar="NAME", help="the continued parameter: k_s, k_r, k_d or C_in")
    p.add_argument("--from", dest="value_from", type=float, required=True, metavar="A", help="start of the range")
    p.add_argument("--to", dest="value_to", type=float, required=True, metavar="B", help="end of the range")
    p.add_argument("--fix", action="append", default=[], metavar="NAME=V",
                   help="another parameter's value (repeatable; default: the --start case's)")
    p.add_argument("--start", choices=CASES, default="R3", help="the Table II case whose coefficients the branch "
                                                                "starts from (default R3)")
    p.add_argument("--max-points", type=int, default=None,
                   help=f"computed orbits at most (default {MAX_POINTS}; --quick {QUICK_POINTS})")
    return p


def parse_params(parser, args, names) -> tuple[dict, float, float]:
    """The fixed parameters (the case's, then ``--fix``) and the range, or one-line refusals."""
    if args.param not in names:
        parser.error(f"--param {args.param!r} is not a parameter of the model; choose one of {', '.join(names)}")
    a, b = args.value_from, args.value_to
    if not (math.isfinite(a) and math.isfinite(b)):
        parser.error(f"--from and --to must be finite numbers, got {a:g} and {b:g}")
    if a == b:
        parser.error(f"--from and --to must differ (both {a:g}): a branch needs a range")
    case = paper.table_ii().loc[args.start]
    params = {n: float(case[n]) for n in names}
    for item in args.fix:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or key not in names:
            parser.error(f"--fix expects NAME=V with NAME one of {', '.join(names)}, got {item!r}")
        if key == args.param:
            parser.error(f"--fix {key}: {key} is the continued parameter (give its range with --from and --to)")
        try:
            params[key] = float(text)
        except ValueError:
            parser.error(f"--fix {item}: {text!r} is not a number")
        if not math.isfinite(params[key]):
            parser.error(f"--fix {item}: must be finite")
    for key, v in [(args.param, a), (args.param, b)] + [(k, params[k]) for k in names if k != args.param]:
        if v < 0:
            parser.error(f"{key} must be >= 0 (a spring stiffness or drive coefficient), got {v:g}")
        if key == "C_in" and v > C_IN_MAX:
            parser.error(f"C_in must be at most {C_IN_MAX:g} (the paper uses 17 to 27), got {v:g}")
    return params, a, b


def start_value(params: dict, name: str, a: float, b: float) -> tuple[float, float | None]:
    """Where the branch starts and, if inside the range, the far end it is also followed back to."""
    v = params[name]
    if min(a, b) < v < max(a, b):
        return v, a
    return a, None


def find_start(wc: WingContinuation, value: float, progress):
    """The first orbit: a transient from rest and Newton, else a collocation solve and Newton."""
    start = wc.start_from_rest(value)
    if start.outcome.ok:
        return start
    progress(f"start: {start.outcome} ({start.note}); trying a collocation solve")
    from ocp.periodic.collocation import Collocation
    from ocp.periodic.problem import PeriodicProblem
    params = {n: float(v) for n, v in zip(wc.names, wc.p(value))}
    res = PeriodicProblem(wc.model, analysis=wc.analysis).transcribe(Collocation(40, 4)).solve(
        **{n: params[n] for n in ("k_s", "k_r", "k_d", "C_in")})
    if not res.in_range:
        return start
    return wc.start_from_state(res.x0, value, f"a collocation solve ({res.status})")


def branch_frame(branch, params: dict) -> pd.DataFrame:
    rows = []
    for r in branch.rows():
        value = r.pop(branch.name)
        rows.append({"point": r.pop("point"), "parameter": branch.name, "value": value,
                     **{n: (value if n == branch.name else params[n]) for n in ("k_s", "k_r", "k_d", "C_in")}, **r})
    df = pd.DataFrame(rows)
    return df[[c for c in BRANCH_COLUMNS if c in df] + [c for c in df if c not in BRANCH_COLUMNS]] if len(df) else df


def bifurcation_frame(branch, params: dict) -> pd.DataFrame:
    rows = []
    for r in branch.bifurcation_rows():
        value = r.pop(branch.name)
        rows.append({"kind": r.pop("kind"), "parameter": branch.name, "value": value,
                     **{n: (value if n == branch.name else params[n]) for n in ("k_s", "k_r", "k_d", "C_in")}, **r})
    if not rows:
        return pd.DataFrame(columns=list(BIFURCATION_COLUMNS))
    df = pd.DataFrame(rows)
    return df[[c for c in BIFURCATION_COLUMNS if c in df] + [c for c in df if c not in BIFURCATION_COLUMNS]]


def summary_lines(branch, start_note: str) -> list[str]:
    lines = [f"branch in {branch.name}: {len(branch.points)} orbits ({branch.outcome}), {branch.evaluations} "
             f"period integrations, {branch.rejected} steps retried shorter, {branch.wall_s:.0f} s; start: {start_note}"]
    vals = branch.parameters
    if vals.size:
        lines.append(f"  {branch.name} from {vals.min():.6g} to {vals.max():.6g}; "
                     f"{sum(p.stable for p in branch.points)} of {len(branch.points)} orbits stable")
    for b in branch.bifurcations:
        c = b.confirmation
        verdict = ("confirmed" if c.confirmed else "no stability change" if c.confirmed is None else
                   "NOT confirmed") if c is not None else "not checked"
        lines.append(f"  {b.kind} at {branch.name} = {b.parameter:.8g}: critical multiplier {b.critical:.5f}, "
                     f"{verdict}{'' if c is None or not c.note else ' (' + c.note + ')'}")
    return lines


def main(argv=None) -> int:
    started = time.perf_counter()
    parser = build_parser()
    args = parser.parse_args(argv)
    spec = spec_from_args(parser, args)
    analysis = analysis_from_args(parser, args)
    names = ("k_s", "k_r", "k_d", "C_in")
    params, a, b = parse_params(parser, args, names)
    if args.max_points is not None and args.max_points < 2:
        parser.error(f"--max-points must be at least 2, got {args.max_points}")
    max_points = args.max_points or (QUICK_POINTS if args.quick else MAX_POINTS)
    log = auto_log(a, b)
    value0, value_from = start_value(params, args.param, a, b)
    span = abs((math.log(b) - math.log(a)) if log else (b - a))
    steps = dict(ARCLENGTH, max_step=QUICK_MAX_STEP) if args.quick else dict(ARCLENGTH)
    arclength = ArclengthOptions(**steps, max_points=max_points, parameter_weight=PARAMETER_SPAN / span)
    options = FollowOptions(arclength=arclength, confirm_options=ConfirmOptions())
    out = prepare_out(parser, args, STUDY, spec, {"param": args.param, "from": a, "to": b, "params": params,
                                                   "start": args.start, "max_points": max_points, "log": log,
                                                   "arclength": steps, "rtol": RTOL}, analysis)
    model = spec.build()
    print(f"continuing {args.param} from {a:g} to {b:g} ({'log' if log else 'linear'}), the others at "
          + ", ".join(f"{n} = {params[n]:g}" for n in names if n != args.param)
          + f"; starting at {args.param} = {value0:g}")
    wc = WingContinuation(model, args.param, params, log_parameter=log, analysis=analysis, rtol=RTOL)
    start = find_start(wc, value0, print)
    print(f"start: {start.outcome} ({start.note})")
    if not start.outcome.ok:
        raise ValueError(f"no periodic wingbeat to start from at {args.param} = {value0:g}: {start.outcome}")
    branch = wc.follow(start, value0, b, options, progress=print, value_from=value_from)
    frame, bifs = branch_frame(branch, params), bifurcation_frame(branch, params)
    extra = {"branch_status": str(branch.outcome), "points": len(branch.points), "evaluations": branch.evaluations,
             "rejected_steps": branch.rejected, "continuation_s": round(branch.wall_s, 3),
             "start_value": value0, "start_note": start.note,
             "bifurcations": [{"kind": x.kind, "value": x.parameter, "confirmed": x.confirmed}
                              for x in branch.bifurcations]}
    with deferred_interrupt():  # every file of this run, or none
        write_csv(frame, out / "branch.csv", index=False)
        write_csv(bifs, out / "bifurcations.csv", index=False)
        plot_branch(frame, bifs, args.param, out / "branch.png", log=log,
                    title=f"{args.start} with " + ", ".join(f"{n} = {params[n]:g}" for n in names if n != args.param))
        written = write_run_record(out, STUDY, spec=spec, analysis=analysis, started=started, extra=extra)
    print("\n".join(summary_lines(branch, start.note)))
    print(f"wrote {', '.join(str(out / n) for n in written)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_main(main))
