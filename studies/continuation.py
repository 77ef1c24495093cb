"""A branch of periodic wingbeats in one parameter, its Floquet multipliers and bifurcations, each confirmed.

``python -m studies.continuation --param NAME --from A --to B [--fix NAME=V ...] [--start R3]
[--max-points N] [--intervals N] [--two-param NAME [--from2 A2 --to2 B2] [--kinds K,...]
[--curve-points N] [--map DIR]] [--quick] [--out DIR] [--reading NAME] [--set NAME=VALUE ...]
[--insect NAME] [--force]``

Follows the periodic wingbeat (one wingbeat, the drive's period) from A to B in ``NAME`` (one of
the model's parameters: k_s, k_r, k_d, C_in) by pseudo-arclength continuation
(:mod:`ocp.continuation`), the other parameters at the Table II case of ``--start`` (default R3:
k_s = 33.92, k_r = 8, k_d = 1410, C_in = 21) changed by ``--fix``. The branch starts at the
case's own value of ``NAME`` when it lies strictly inside the range (and is followed both
ways), else at A; its first orbit comes from a 40-wingbeat transient from rest followed by
Newton on the period map (if that fails, from a collocation solve, ``ocp.periodic.problem``);
``--intervals N`` shoots every orbit over N intervals (``ocp.continuation.periodic``: for
strongly unstable orbits).
A range spanning a factor of 10 or more is continued in log. Every bifurcation (fold, branch
point, period doubling, torus) is located and confirmed by CVODES transients on both sides, a
branch point by its second branch; at a period doubling the doubled orbit is switched to and
followed to the end of the range.

Writes ``branch.csv`` (one row per orbit, located bifurcations included, in branch order),
``bifurcations.csv``, ``branch.png`` (L and PL against the parameter: stable solid, unstable
dashed, bifurcations marked), ``doubled_branch.csv`` where a doubled orbit was followed (its
orbits as branch.csv's rows, without the wingbeat's measures, which are over one period),
``run.json`` and ``fingerprint.json``. ``--quick`` takes steps up to
three times longer and stops after 25 points (default 400). Progress lines (one per orbit and per bifurcation) go to stdout.

Two parameters: ``--two-param NAME [--from2 A2 --to2 B2] [--kinds K,...] [--curve-points N]
[--map DIR]`` then continues every bifurcation of the branch whose kind is in ``--kinds``
(default fold, period_doubling, torus, branch_point; a branch point on the half-period map,
``ocp.continuation.curves``) as a curve in ``(PARAM, NAME)`` over the box ``[A, B] x [A2, B2]``
(``--from2``/``--to2`` default to the Figure 4 map's range of NAME when it is k_r or k_d; a
bifurcation that lies on a curve already computed is not continued again), and writes
``curves.csv`` (one row per orbit of every curve, its special points and ends labelled). When
the two parameters are k_r and k_d it also reads the Figure 4 map (``DIR/sweep.csv`` of
``python -m studies.sweep --out DIR``, at this run's k_s and C_in), or computes it into
``OUT/map/`` (the paper's grid; ``--quick``: the sweep's quick grid) with the library call
``studies.sweep`` makes, and writes ``boundaries.csv`` (for every pair of neighbouring cells in
different regions, a failed cell being region "none": which computed curve passes between
them, or none) and ``curves.png`` (the curves over the regions). ``--quick`` stops each run of
a curve after 8 points (default 300).
"""
from __future__ import annotations

import math
import time

import pandas as pd

from pathlib import Path

import numpy as np

from ocp.continuation.arclength import ArclengthOptions
from ocp.continuation.confirm import ConfirmOptions
from ocp.continuation.curves import CurveOptions
from ocp.continuation.follow import FollowOptions
from ocp.continuation.records import CURVE_KINDS
from ocp.continuation.wing import WingContinuation, auto_log
from ocp.interrupt import deferred_interrupt
from studies import paper
from studies.atomic import write_csv
from studies.cli import C_IN_MAX, analysis_from_args, make_parser, run_main, spec_from_args
from studies.plots.continuation import plot_branch, plot_curves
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
DOUBLED_FILE = "doubled_branch.csv"
"""The doubled orbits followed from the branch's period doublings (written only when there are some)."""
BIFURCATION_COLUMNS = ("kind", "parameter", "value", "k_s", "k_r", "k_d", "C_in", "L", "PL", "confirmed",
                       "stability_change", "critical_re", "critical_im", "critical_abs")
"""The first columns of bifurcations.csv."""
QUICK_CURVE_POINTS = 8
CURVE_POINTS = 300
"""Points of each run of a curve (each way from its start) at most, --quick and not."""
CURVE_ARCLENGTH = dict(ARCLENGTH, fast_iterations=4)
"""A curve's step control: the branch's, a step growing after at most 4 Newton steps (the
corrector's row of the test function is a chord, one Newton step slower than the branch's)."""
QUICK_CURVE_STEP = 0.5
"""``--quick``'s first step of a curve (the full run's is ``CURVE_ARCLENGTH["step"]``)."""
CURVE_SPAN = 20.0
"""Each parameter's share of a curve's arclength across the box (weighted norm), as
PARAMETER_SPAN is the branch's: a curve crossing the box takes at least CURVE_SPAN / max_step
steps."""
ON_CURVE_TOL = 0.02
"""A bifurcation lies on a curve already computed when its (weighted) parameter coordinates are
within this of the curve's polyline (the curves' parameter span is CURVE_SPAN)."""
MAP_PARAMETERS = ("k_d", "k_r")
"""The Figure 4 map's axes (x, y)."""
CURVE_COLUMNS = ("curve", "kind", "start_value", "parameter_1", "parameter_2", "point", "k_s", "k_r", "k_d", "C_in",
                 "arclength", "label", "L", "PL", "test", "critical_re", "critical_im", "critical_abs",
                 "max_modulus", "n_unstable", "n_unstable_other")
"""The first columns of curves.csv."""
CURVE_TESTS = ("test_pair_cosine", "test_angle", "test_cusp")
"""The special points' test columns of curves.csv (torus curves: the first two; fold curves: the last)."""
BOUNDARY_COLUMNS = ("k_r_a", "k_d_a", "region_a", "k_r_b", "k_d_b", "region_b", "direction", "boundary",
                    "explained_by", "kinds", "crossing_k_r", "crossing_k_d", "loss_of_stability", "status_a",
                    "status_b", "L_a", "L_b", "PL_a", "PL_b")
"""The columns of boundaries.csv."""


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
    p.add_argument("--intervals", type=int, default=1, metavar="N",
                   help="shooting intervals of every orbit (default 1: single shooting; a few for strongly "
                        "unstable orbits, ocp.continuation.periodic)")
    p.add_argument("--two-param", default=None, metavar="NAME",
                   help="continue the branch's bifurcations as curves in (--param, NAME)")
    p.add_argument("--from2", type=float, default=None, metavar="A2",
                   help="start of NAME's range (default: the Figure 4 map's for k_r or k_d)")
    p.add_argument("--to2", type=float, default=None, metavar="B2", help="end of NAME's range")
    p.add_argument("--kinds", default=",".join(CURVE_KINDS), metavar="K,...",
                   help=f"the bifurcations continued in two parameters (default {','.join(CURVE_KINDS)})")
    p.add_argument("--curve-points", type=int, default=None,
                   help=f"points of each run of a curve at most (default {CURVE_POINTS}; --quick "
                        f"{QUICK_CURVE_POINTS})")
    p.add_argument("--map", type=Path, default=None, metavar="DIR",
                   help="the Figure 4 map to draw the curves over: DIR/sweep.csv of python -m studies.sweep "
                        "(default: computed into OUT/map)")
    return p


def parse_two_param(parser, args, names, params) -> dict | None:
    """The two-parameter settings (None without --two-param), or one-line refusals."""
    two = args.two_param
    if two is None:
        for opt, v in (("--from2", args.from2), ("--to2", args.to2), ("--map", args.map),
                       ("--curve-points", args.curve_points)):
            if v is not None:
                parser.error(f"{opt} needs --two-param NAME")
        return None
    if two not in names:
        parser.error(f"--two-param {two!r} is not a parameter of the model; choose one of {', '.join(names)}")
    if two == args.param:
        parser.error(f"--two-param {two}: the second parameter must differ from --param {args.param}")
    figure4 = {"k_r": paper.FIGURE4_K_R[:2], "k_d": paper.FIGURE4_K_D[:2]}
    lo = args.from2 if args.from2 is not None else figure4.get(two, (None, None))[0]
    hi = args.to2 if args.to2 is not None else figure4.get(two, (None, None))[1]
    if lo is None or hi is None:
        parser.error(f"--two-param {two} needs --from2 and --to2 (the map's range is known only for k_r and k_d)")
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo == hi:
        parser.error(f"--from2 and --to2 must be two different finite numbers, got {lo:g} and {hi:g}")
    if min(lo, hi) < 0:
        parser.error(f"{two} must be >= 0, got the range {lo:g} to {hi:g}")
    if not min(lo, hi) <= params[two] <= max(lo, hi):
        parser.error(f"{two} = {params[two]:g} of the branch lies outside --from2/--to2 ({lo:g} to {hi:g})")
    kinds = tuple(k.strip() for k in args.kinds.split(",") if k.strip())
    bad = [k for k in kinds if k not in CURVE_KINDS]
    if bad or not kinds:
        parser.error(f"--kinds must be among {','.join(CURVE_KINDS)}, got {args.kinds!r}")
    if args.curve_points is not None and args.curve_points < 2:
        parser.error(f"--curve-points must be at least 2, got {args.curve_points}")
    on_map = {args.param, two} == set(MAP_PARAMETERS)
    if args.map is not None:
        if not on_map:
            parser.error(f"--map: the Figure 4 map is over k_r and k_d, not ({args.param}, {two})")
        if not (args.map / "sweep.csv").is_file():
            parser.error(f"--map {args.map}: no sweep.csv there (write one with python -m studies.sweep --out DIR)")
    return {"name": two, "range": (lo, hi), "kinds": kinds, "on_map": on_map,
            "points": args.curve_points or (QUICK_CURVE_POINTS if args.quick else CURVE_POINTS)}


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


def doubled_frame(branch, params: dict) -> pd.DataFrame | None:
    """The doubled orbits' branches of the branch's period doublings (``Bifurcation.doubled``), as
    branch.csv's rows with ``doubled_from`` (the doubling's value); None when there are none."""
    frames = [branch_frame(b.doubled, params).assign(doubled_from=b.parameter)
              for b in branch.bifurcations if b.doubled is not None and b.doubled.points]
    return pd.concat(frames, ignore_index=True) if frames else None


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
        if b.doubled is not None and b.doubled.points:
            d = b.doubled
            lines.append(f"    the doubled orbit ({DOUBLED_FILE}): {len(d.points)} orbits from {branch.name} = "
                         f"{d.parameters[0]:.6g} to {d.parameters[-1]:.6g} ({d.outcome}), "
                         f"{sum(p.stable for p in d.points)} stable")
    return lines


# --- two parameters ----------------------------------------------------------------------
def _weighted(curve_or_coords, weights) -> np.ndarray:
    return np.asarray(curve_or_coords, float) * np.asarray(weights, float)


def _distance_to_polyline(point, poly) -> float:
    """Euclidean distance from a 2-d point to a polyline ((N, 2), N >= 1)."""
    point, poly = np.asarray(point, float), np.asarray(poly, float)
    if len(poly) == 1:
        return float(np.hypot(*(poly[0] - point)))
    a, b = poly[:-1], poly[1:]
    d = b - a
    L2 = np.sum(d * d, axis=1)
    t = np.clip(np.sum((point - a) * d, axis=1) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    return float(np.min(np.hypot(*(a + t[:, None] * d - point).T)))


def follow_curves(wc: WingContinuation, branch, second: str, box, kinds, options: CurveOptions, weights,
                  log_second: bool, progress) -> list[dict]:
    """Every bifurcation of ``branch`` continued in ``(branch.name, second)`` over ``box``.

    Returns one dict per bifurcation: ``bifurcation``, ``curve`` (a ``Curve`` or None), ``id``
    (1, 2, ... of the curves computed, or None) and ``note`` (why none: not in ``kinds``, on
    a curve already computed, refused).
    """
    out, done = [], []
    for b in branch.bifurcations:
        entry = {"bifurcation": b, "curve": None, "id": None, "note": ""}
        out.append(entry)
        if b.kind not in kinds:
            entry["note"] = f"{b.kind} not in --kinds"
            continue
        start = _weighted((wc.system.coordinate(b.parameter),
                           math.log(wc.params[second]) if log_second else wc.params[second]), weights)
        on = [e for e in done if e["curve"].kind == b.kind and len(e["curve"].points) and _distance_to_polyline(
            start, _weighted([p.coordinates for p in e["curve"].points], weights)) < ON_CURVE_TOL]
        if on:
            entry["note"] = f"on curve {on[0]['id']} (computed from {on[0]['bifurcation'].parameter:.6g})"
            progress(f"{b.kind} at {branch.name} = {b.parameter:.8g}: {entry['note']}")
            continue
        progress(f"continuing the {b.kind} at {branch.name} = {b.parameter:.8g} in ({branch.name}, {second})")
        try:
            curve = wc.curve(b, second, box, options, log_second=log_second, weight=weights[0], progress=progress)
        except ValueError as err:
            entry["note"] = f"not continued: {err}"
            progress(entry["note"])
            continue
        entry["curve"], entry["id"] = curve, len(done) + 1
        done.append(entry)
        progress(f"curve {entry['id']} ({b.kind}): {len(curve.points)} orbits, ends "
                 f"{curve.ends[0].kind} and {curve.ends[1].kind} ({curve.outcome}), {curve.evaluations} period "
                 f"integrations, {curve.wall_s:.0f} s")
    return out


def curve_frame(entries, params: dict) -> pd.DataFrame:
    """curves.csv: one row per orbit of every curve (:data:`CURVE_COLUMNS` first)."""
    rows = []
    for e in entries:
        c = e["curve"]
        if c is None:
            continue
        n1, n2 = c.names
        for pt in c.points:
            r = pt.row(c.names)
            v1, v2 = r.pop(n1), r.pop(n2)
            r["tangent_1"], r["tangent_2"] = r.pop(f"tangent_{n1}"), r.pop(f"tangent_{n2}")
            values = dict(params, **{n1: v1, n2: v2})
            rows.append({"curve": e["id"], "kind": c.kind, "start_value": e["bifurcation"].parameter,
                         "parameter_1": n1, "parameter_2": n2, "point": r.pop("point"),
                         **{n: values[n] for n in ("k_s", "k_r", "k_d", "C_in")}, **r})
    if not rows:
        return pd.DataFrame(columns=list(CURVE_COLUMNS) + list(CURVE_TESTS))
    df = pd.DataFrame(rows)
    for c in CURVE_TESTS:  # every kind's columns, blank where a kind has none: one set of columns
        if c not in df:
            df[c] = math.nan
    return df[[c for c in CURVE_COLUMNS if c in df] + [c for c in df if c not in CURVE_COLUMNS]]


def load_map(folder: Path, k_s: float, C_in: float) -> pd.DataFrame:
    """The cells of ``folder/sweep.csv`` at this ``k_s`` and ``C_in`` (ValueError when none)."""
    df = pd.read_csv(folder / "sweep.csv", keep_default_na=True)
    missing = [c for c in ("k_r", "k_d", "region", "status") if c not in df]
    if missing:
        raise ValueError(f"--map {folder}: sweep.csv lacks {', '.join(missing)}")
    for name, v in (("k_s", k_s), ("C_in", C_in)):
        if name in df:
            df = df[np.isclose(df[name].astype(float), v, rtol=1e-12, atol=0)]
    if not len(df):
        raise ValueError(f"--map {folder}: sweep.csv holds no case at k_s = {k_s:g}, C_in = {C_in:g}")
    return df.reset_index(drop=True)


def compute_map(out: Path, spec, analysis, quick: bool, k_s: float, C_in: float) -> pd.DataFrame:
    """The Figure 4 map at ``k_s``, ``C_in`` (the paper's grid, or the sweep's quick grid) into
    ``out/map/sweep.csv``, by the calls ``studies.sweep`` makes (resumed when it exists)."""
    from ocp.parallel.grid import SweepGrid, axis_values
    from ocp.parallel.sweep import run_sweep
    from studies.regions import finish_regions
    from studies.sweep import PAPER_GRID, QUICK_GRID, sweep_options

    grid_axes = QUICK_GRID if quick else PAPER_GRID
    grid = SweepGrid(axis_values(*grid_axes["k_r"], name="k_r"), axis_values(*grid_axes["k_d"], name="k_d"),
                     (k_s,), (C_in,))
    folder = out / "map"
    folder.mkdir(exist_ok=True)
    report = run_sweep(grid, folder / "sweep.csv", sweep_options(quick, "rk4", analysis), spec=spec)
    if not report.complete:
        raise RuntimeError("the map's sweep did not complete")
    finish_regions(folder / "sweep.csv", grid.cases())
    return load_map(folder, k_s, C_in)


def region_label(value) -> str:
    """A map cell's region as text: "1".."4", or "none" (a failed case)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        return "none"
    return str(int(v)) if math.isfinite(v) else "none"


def neighbour_pairs(cells: pd.DataFrame) -> list[tuple[int, int, str]]:
    """``(i, j, axis)`` of every pair of cells next to each other on the map's grid: consecutive
    k_d at the same k_r (axis "k_d") or consecutive k_r at the same k_d (axis "k_r")."""
    pairs = []
    for axis, other in (("k_d", "k_r"), ("k_r", "k_d")):
        values = np.sort(cells[axis].unique())
        nxt = {a: b for a, b in zip(values[:-1], values[1:])}
        index = {(r[axis], r[other]): i for i, r in cells[[axis, other]].iterrows()}
        for (v, w), i in index.items():
            j = index.get((nxt.get(v), w))
            if j is not None:
                pairs.append((i, j, axis))
    return pairs


def _segment_hits(p, q, a, b):
    """Parameters ``(t, u)`` in [0, 1]^2 where ``p + t (q - p) = a + u (b - a)``, or None."""
    r, s_ = q - p, b - a
    den = r[0] * s_[1] - r[1] * s_[0]
    if den == 0:
        return None
    d = a - p
    t = (d[0] * s_[1] - d[1] * s_[0]) / den
    u = (d[0] * r[1] - d[1] * r[0]) / den
    return (t, u) if 0 <= t <= 1 and 0 <= u <= 1 else None


def crossings(p, q, poly, closed: bool = False) -> list[tuple[float, int, float]]:
    """Where the segment ``p -> q`` crosses the polyline ``poly`` ((N, 2); closed: back to its first
    point): ``(t along p -> q, segment index, u along that segment)``."""
    poly = np.asarray(poly, float)
    if closed and len(poly) > 2:
        poly = np.vstack([poly, poly[:1]])
    out = []
    for k in range(len(poly) - 1):
        hit = _segment_hits(np.asarray(p, float), np.asarray(q, float), poly[k], poly[k + 1])
        if hit is not None:
            out.append((hit[0], k, hit[1]))
    return sorted(out)


def boundary_frame(cells: pd.DataFrame, entries, to_plane) -> pd.DataFrame:
    """boundaries.csv: every pair of neighbouring cells in different regions, and which computed
    curve passes between them (:data:`BOUNDARY_COLUMNS`).

    ``to_plane(k_d, k_r) -> (x, y)`` is the plane in which the cells and the curves are
    compared (the curves' continuation coordinates: a cell segment is axis-parallel in any of
    them, and each curve is a polyline of its points there).
    """
    curves = []
    for e in entries:
        c = e["curve"]
        if c is None or not len(c.points):
            continue
        kd = c.parameters[:, c.names.index("k_d")]
        kr = c.parameters[:, c.names.index("k_r")]
        curves.append((e["id"], c, np.array([to_plane(a, b) for a, b in zip(kd, kr)])))
    rows = []
    for i, j, axis in neighbour_pairs(cells):
        a, b = cells.loc[i], cells.loc[j]
        ra, rb = region_label(a["region"]), region_label(b["region"])
        if ra == rb:
            continue
        pa, pb = np.array(to_plane(a.k_d, a.k_r)), np.array(to_plane(b.k_d, b.k_r))
        hits = []
        for cid, c, poly in curves:
            for t, k, u in crossings(pa, pb, poly, closed=c.closed):
                hits.append((t, cid, c, k, u))
        hits.sort(key=lambda h: h[0])
        row = {"k_r_a": a.k_r, "k_d_a": a.k_d, "region_a": ra, "k_r_b": b.k_r, "k_d_b": b.k_d, "region_b": rb,
               "direction": axis, "boundary": "bifurcation" if hits else "not explained",
               "explained_by": ";".join(dict.fromkeys(f"{h[2].kind} {h[1]}" for h in hits)),
               "kinds": ";".join(dict.fromkeys(h[2].kind for h in hits)),
               "crossing_k_r": math.nan, "crossing_k_d": math.nan, "loss_of_stability": None,
               "status_a": a.get("status", ""), "status_b": b.get("status", ""),
               "L_a": a.get("L", math.nan), "L_b": b.get("L", math.nan),
               "PL_a": a.get("PL", math.nan), "PL_b": b.get("PL", math.nan)}
        if hits:
            t, _, c, k, u = hits[0]
            pts = c.points
            n = len(pts)
            p0, p1 = pts[k % n], pts[(k + 1) % n]
            v = (1 - u) * np.asarray(p0.parameters) + u * np.asarray(p1.parameters)
            row["crossing_k_d"], row["crossing_k_r"] = float(v[c.names.index("k_d")]), float(v[c.names.index("k_r")])
            nearer = p0 if u < 0.5 else p1
            row["loss_of_stability"] = bool(nearer.n_unstable_other == 0)
        rows.append(row)
    return pd.DataFrame(rows, columns=list(BOUNDARY_COLUMNS))


def same_region_crossings(cells: pd.DataFrame, entries, to_plane) -> int:
    """Pairs of neighbouring cells in the same region with a computed curve between them."""
    everything = cells.assign(region=range(len(cells)))  # every cell its own region: every pair
    table = boundary_frame(everything, entries, to_plane)
    same = {(r.k_r_a, r.k_d_a, r.k_r_b, r.k_d_b) for r in table.itertuples() if r.boundary == "bifurcation"}
    labels = {(r.k_r, r.k_d): region_label(r.region) for r in cells.itertuples()}
    return sum(labels[(a, b)] == labels[(c, d)] for a, b, c, d in same)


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
    two = parse_two_param(parser, args, names, params)
    if args.intervals < 1:
        parser.error(f"--intervals must be at least 1, got {args.intervals}")
    log = auto_log(a, b)
    value0, value_from = start_value(params, args.param, a, b)
    span = abs((math.log(b) - math.log(a)) if log else (b - a))
    steps = dict(ARCLENGTH, max_step=QUICK_MAX_STEP) if args.quick else dict(ARCLENGTH)
    arclength = ArclengthOptions(**steps, max_points=max_points, parameter_weight=PARAMETER_SPAN / span)
    options = FollowOptions(arclength=arclength, confirm_options=ConfirmOptions())
    settings = {"param": args.param, "from": a, "to": b, "params": params, "start": args.start,
                "max_points": max_points, "log": log, "arclength": steps, "rtol": RTOL, "intervals": args.intervals}
    if two is not None:
        settings["two_param"] = {"name": two["name"], "range": list(two["range"]), "kinds": list(two["kinds"]),
                                 "points": two["points"], "map": None if args.map is None else str(args.map.resolve())}
    out = prepare_out(parser, args, STUDY, spec, settings, analysis)
    model = spec.build()
    print(f"continuing {args.param} from {a:g} to {b:g} ({'log' if log else 'linear'}), the others at "
          + ", ".join(f"{n} = {params[n]:g}" for n in names if n != args.param)
          + f"; starting at {args.param} = {value0:g}")
    wc = WingContinuation(model, args.param, params, log_parameter=log, analysis=analysis, rtol=RTOL,
                          intervals=args.intervals)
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
    two_out = None if two is None else two_parameters(args, two, wc, branch, params, (a, b), log, out, spec,
                                                       analysis)
    if two_out is not None:
        extra["two_param"] = two_out["record"]
    with deferred_interrupt():  # every file of this run, or none
        write_csv(frame, out / "branch.csv", index=False)
        write_csv(bifs, out / "bifurcations.csv", index=False)
        doubled = doubled_frame(branch, params)
        if doubled is not None:
            write_csv(doubled, out / DOUBLED_FILE, index=False)
        plot_branch(frame, bifs, args.param, out / "branch.png", log=log,
                    title=f"{args.start} with " + ", ".join(f"{n} = {params[n]:g}" for n in names if n != args.param))
        if two_out is not None:
            write_csv(two_out["curves"], out / "curves.csv", index=False)
            if two_out["boundaries"] is not None:
                write_csv(two_out["boundaries"], out / "boundaries.csv", index=False)
                plot_curves(two_out["cells"], two_out["curves"], two_out["boundaries"], out / "curves.png",
                            title=two_out["title"])
        written = write_run_record(out, STUDY, spec=spec, analysis=analysis, started=started, extra=extra)
    print("\n".join(summary_lines(branch, start.note)))
    if two_out is not None:
        print("\n".join(two_out["lines"]))
    print(f"wrote {', '.join(str(out / n) for n in written)}")
    return 0


def two_parameters(args, two: dict, wc: WingContinuation, branch, params: dict, box1, log1: bool, out: Path, spec,
                   analysis) -> dict:
    """The curves of the branch's bifurcations, and over the Figure 4 map the boundary table:
    what :func:`main` writes for ``--two-param`` (frames, the run record's entry, summary lines)."""
    name = two["name"]
    lo2, hi2 = two["range"]
    log2 = auto_log(lo2, hi2)
    span1 = abs((math.log(box1[1]) - math.log(box1[0])) if log1 else (box1[1] - box1[0]))
    span2 = abs((math.log(hi2) - math.log(lo2)) if log2 else (hi2 - lo2))
    weights = (CURVE_SPAN / span1, CURVE_SPAN / span2)
    steps = (dict(CURVE_ARCLENGTH, max_step=QUICK_MAX_STEP, step=QUICK_CURVE_STEP) if args.quick
             else dict(CURVE_ARCLENGTH))
    options = CurveOptions(arclength=ArclengthOptions(**steps, max_points=two["points"], parameter_weight=weights[1]))
    box = ((min(box1), max(box1)), (min(lo2, hi2), max(lo2, hi2)))
    entries = follow_curves(wc, branch, name, box, two["kinds"], options, weights, log2, print)
    curves = curve_frame(entries, params)
    record = {"name": name, "box": [list(box[0]), list(box[1])], "log": [log1, log2],
              "curves": [{"id": e["id"], "kind": e["bifurcation"].kind, "start_value": e["bifurcation"].parameter,
                          "note": e["note"],
                          **({} if e["curve"] is None else {
                              "points": len(e["curve"].points), "outcome": str(e["curve"].outcome),
                              "ends": [x.kind for x in e["curve"].ends],
                              "specials": [{"kind": sp.kind, "values": list(sp.point.parameters)}
                                           for sp in e["curve"].specials],
                              "evaluations": e["curve"].evaluations, "wall_s": round(e["curve"].wall_s, 3)})}
                         for e in entries]}
    lines = []
    for e in entries:
        c = e["curve"]
        if c is None:
            lines.append(f"  {e['bifurcation'].kind} at {branch.name} = {e['bifurcation'].parameter:.8g}: {e['note']}")
            continue
        if not len(c.points):
            lines.append(f"  curve {e['id']}: {c.kind} from {branch.name} = {e['bifurcation'].parameter:.8g}: "
                         f"no orbit ({c.outcome})")
            continue
        pv = c.parameters
        lines.append(f"  curve {e['id']}: {c.kind} from {branch.name} = {e['bifurcation'].parameter:.8g}, "
                     f"{len(c.points)} orbits, {c.names[0]} {pv[:, 0].min():.6g}..{pv[:, 0].max():.6g}, "
                     f"{c.names[1]} {pv[:, 1].min():.6g}..{pv[:, 1].max():.6g}; ends {c.ends[0].kind}, "
                     f"{c.ends[1].kind} ({c.outcome})" + "".join(
                         f"; {sp.kind} at ({sp.point.parameters[0]:.6g}, {sp.point.parameters[1]:.6g})"
                         for sp in c.specials))
    result = {"curves": curves, "boundaries": None, "cells": None, "record": record, "lines": lines, "title": ""}
    if not two["on_map"]:
        return result
    k_s, C_in = params["k_s"], params["C_in"]
    if args.map is not None:
        cells, source = load_map(args.map, k_s, C_in), str(args.map / "sweep.csv")
    else:
        print(f"computing the Figure 4 map at k_s = {k_s:g}, C_in = {C_in:g} into {out / 'map'}")
        cells, source = compute_map(out, spec, analysis, args.quick, k_s, C_in), str(out / "map" / "sweep.csv")
    logs = dict(zip((branch.name, name), (log1, log2)))

    def to_plane(k_d, k_r):
        return (math.log(k_d) if logs["k_d"] else k_d, math.log(k_r) if logs["k_r"] else k_r)

    table = boundary_frame(cells, entries, to_plane)
    n_bif = int((table.boundary == "bifurcation").sum())
    same = same_region_crossings(cells, entries, to_plane)
    record["map"] = {"source": source, "cells": len(cells), "boundary_pairs": len(table),
                     "explained": n_bif, "not_explained": len(table) - n_bif,
                     "curve_crossings_within_a_region": same}
    lines.append(f"  map ({source}, {len(cells)} cells): {len(table)} pairs of neighbouring cells in different "
                 f"regions, {n_bif} with a computed curve between them, {len(table) - n_bif} without; "
                 f"{same} pairs in the same region have a curve between them")
    result.update(boundaries=table, cells=cells,
                  title=f"{args.start}'s branch in {branch.name} at {name} = {params[name]:g}; k_s = {k_s:g}, "
                        f"C_in = {C_in:g}")
    return result


if __name__ == "__main__":
    raise SystemExit(run_main(main))
