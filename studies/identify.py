"""Identify spring stiffnesses, drive and shared model quantities from observed wingbeat features.

``python -m studies.identify --target FILE.csv [--free k_r k_d ...] [--share C_rd ...] [--out DIR]
[--profile-points N] [--quick] [--reading NAME] [--set NAME=VALUE ...] [--force]`` fits the
quantities by :class:`ocp.identify.Identifier` (one periodic orbit per target in one NLP), checks
every fitted orbit (CVODES shooting, Floquet multipliers, transient from rest), computes the
singular values of the weighted feature Jacobian and a profile of every fitted quantity, and
writes ``identified.csv``, ``features.csv`` (target against fitted), ``orbits.csv`` (each
orbit's checks), ``profiles.csv``, ``singular_values.csv``, ``wingbeats.png``, ``profiles.png``
and ``run.json``. The target file's format is in ``docs/identify.md``; examples ship in
``studies/data/targets/`` (``--target synthetic_r3`` names a shipped one).

``--quick``: a 12 x 4 mesh, the first target only, 3 profile points. ``--multistart``: also start
from 0.5 and 2 times each free quantity (every combination, at most 27 starts).
"""
from __future__ import annotations

import math
import time
from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd

from dynamics import ModelSpec
from dynamics.equations import PARAM_NAMES
from ocp.identify import (FEATURES, SHARED_QUANTITIES, Feature, Identifier, IdentifyOptions,
                          Target, quantity_unit)
from ocp.interrupt import deferred_interrupt
from ocp.periodic.collocation import Collocation
from studies import paper
from studies.atomic import write_csv
from studies.cli import analysis_from_args, check_c_in, make_parser, run_main, spec_from_args
from studies.plots.identify import plot_profiles, plot_wingbeats
from studies.records import prepare_out, write_run_record

STUDY = "identify"
TARGET_COLUMNS = ("target", "feature", "value", "sigma")
"""Required columns of a target file (further columns, e.g. ``source``, are kept as notes)."""
MODEL_ROWS = {"f_hz": "wingbeat (drive) frequency [Hz], Morphology.f of every target"}
"""Rows of a target file that set a model quantity instead of a feature or a coefficient."""
IDENTIFIED_COLUMNS = ("quantity", "unit", "value", "start", "lower_bound", "upper_bound", "std_linear",
                      "ci95_low", "ci95_high", "identifiable", "verdict")
FEATURE_COLUMNS = ("target", "feature", "unit", "target_value", "sigma", "fitted", "weighted_residual",
                   "fitted_nlp", "offset", "verdict")
ORBIT_COLUMNS = ("target", "k_s", "k_r", "k_d", "C_in", "L", "PL", "L_transient", "PL_transient",
                 "max_floquet_modulus", "stable", "periodicity_residual", "verdict", "refine_note")
PROFILE_COLUMNS = ("quantity", "value", "chi2", "delta_chi2", "status")
SINGULAR_COLUMNS = ("index", "singular_value", "relative", "direction")


def shipped_targets() -> list[str]:
    """Names of the target files shipped in ``studies/data/targets/``."""
    folder = resources.files("studies") / "data" / "targets"
    return sorted(p.name[:-4] for p in folder.iterdir() if p.name.endswith(".csv"))


def target_path(text: str) -> Path:
    """A target file: a path, or the name of a shipped one."""
    path = Path(text)
    if path.is_file():
        return path
    shipped = resources.files("studies") / "data" / "targets" / f"{text.removesuffix('.csv')}.csv"
    if shipped.is_file():
        return Path(str(shipped))
    raise ValueError(f"--target {text}: no such file (nor a shipped target: {', '.join(shipped_targets())})")


def read_targets(path) -> tuple[list[Target], dict]:
    """Targets of a target file, and its model rows (``f_hz``).

    Each row is one ``feature`` of one ``target``: a feature of :data:`ocp.identify.FEATURES`
    with its ``value`` and ``sigma`` (> 0, same unit), a coefficient (k_s, k_r, k_d, C_in:
    ``value`` is its fixed or starting value, ``sigma`` empty), or a model row of
    :data:`MODEL_ROWS` (the same value for every target).

    Raises
    ------
    ValueError
        Naming the file, the row and what to change.
    """
    path = Path(path)
    try:
        df = pd.read_csv(path, comment="#", skipinitialspace=True)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as err:
        raise ValueError(f"target file {path}: cannot read it as CSV ({err})") from None
    except UnicodeDecodeError:  # a ValueError whose text names neither the file nor the fix
        raise ValueError(f"target file {path}: not UTF-8 text; save it as UTF-8 CSV") from None
    missing = [c for c in TARGET_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"target file {path}: missing column(s) {missing}; a target file has columns "
                         f"{', '.join(TARGET_COLUMNS)} (docs/identify.md)")
    feats, coefs, model, order = {}, {}, {}, []
    for i, r in df.iterrows():
        row = i + 2  # the header is line 1
        name, feat = str(r.target).strip(), str(r.feature).strip()
        try:
            value = float(r.value)
        except (TypeError, ValueError):
            raise ValueError(f"target file {path}, line {row}: value {r.value!r} is not a number") from None
        if not math.isfinite(value):
            raise ValueError(f"target file {path}, line {row}: value of {feat} is missing or not finite")
        if name not in order:
            order.append(name)
        if feat in PARAM_NAMES:
            coefs.setdefault(name, {})[feat] = value
        elif feat in MODEL_ROWS:
            if feat in model and model[feat] != value:
                raise ValueError(f"target file {path}, line {row}: {feat} = {value} differs from another "
                                 f"target's {model[feat]}; the model is shared, give one value")
            model[feat] = value
        elif feat in FEATURES:
            try:
                feats.setdefault(name, []).append(Feature(feat, value, float(r.sigma)))
            except (TypeError, ValueError) as err:
                raise ValueError(f"target file {path}, line {row}: {err}") from None
        else:
            raise ValueError(f"target file {path}, line {row}: unknown feature {feat!r}; features: "
                             f"{', '.join(FEATURES)}; coefficients: {', '.join(PARAM_NAMES)}; model rows: "
                             f"{', '.join(MODEL_ROWS)}")
    targets = []
    for name in order:
        if name not in feats:
            raise ValueError(f"target file {path}: target {name!r} has no feature rows (only coefficients)")
        try:
            # a coefficient the file does not give is Table II's R3 value (docs/identify.md)
            targets.append(Target(name, tuple(feats[name]), {**paper.r3_coefficients(), **coefs.get(name, {})}))
        except ValueError as err:
            raise ValueError(f"target file {path}: {err}") from None
    if not targets:
        raise ValueError(f"target file {path}: no rows")
    return targets, model


def build_parser():
    parser = make_parser(STUDY, __doc__.splitlines()[0])
    parser.add_argument("--target", required=True, metavar="FILE.csv",
                        help="target file (docs/identify.md) or the name of a shipped one: "
                             + ", ".join(shipped_targets()))
    parser.add_argument("--free", nargs="*", default=["k_r", "k_d"], metavar="COEF",
                        help=f"coefficients fitted per target, among {', '.join(PARAM_NAMES)} (default k_r k_d)")
    parser.add_argument("--share", nargs="*", default=[], metavar="QUANTITY",
                        help="quantities fitted once for all targets: a coefficient or "
                             + ", ".join(SHARED_QUANTITIES))
    parser.add_argument("--profile-points", type=int, default=None,
                        help="grid points of each profile (default 7; --quick 3; 0: no profiles)")
    parser.add_argument("--multistart", action="store_true",
                        help="also start from 0.5 and 2 times every free quantity's start value (all combinations, "
                             "at most 27); the best fit whose orbits are all accepted is reported")
    parser.add_argument("--no-nlp-cache", action="store_true", help="build the NLP instead of loading it")
    return parser


DIMENSIONLESS = ("-", "")
"""How the unit column of identified.csv and features.csv writes a dimensionless quantity."""


def with_unit(value: str, unit: str) -> str:
    """``value`` followed by ``unit``, or alone when the quantity is dimensionless (:data:`DIMENSIONLESS`):
    a bare "-" after a number reads as a minus sign (``k_r = 7.99942 -``)."""
    return value if unit.strip() in DIMENSIONLESS else f"{value} {unit.strip()}"


def identified_line(row: dict) -> str:
    """The console line of one :func:`identified_rows` row: value with its unit, linearized std, verdict."""
    return (f"{row['quantity']} = {with_unit(format(row['value'], '.6g'), row['unit'])} "
            f"(linearized std {row['std_linear']:.3g}): {row['verdict']}")


def identified_rows(ident: Identifier, fit, idf, profiles: dict) -> list[dict]:
    rows = []
    for n in ident.theta_names:
        pr = profiles.get(n)
        lo, hi = ident.bounds(n)
        sd = idf.std[n] if idf is not None else math.nan
        ci = pr.ci if pr is not None else (math.nan, math.nan)
        if pr is not None:
            verdict = pr.verdict
            ok = verdict.startswith("identifiable")
        elif idf is not None:
            ok = math.isfinite(sd) and sd < abs(fit.values[n])
            verdict = (f"linearized only: 95 % +- {1.96 * sd:.4g}" if math.isfinite(sd)
                       else "NOT identifiable: the Jacobian is rank deficient")
        else:
            ok, verdict = False, "not analysed"
        rows.append(dict(quantity=n, unit=quantity_unit(n), value=fit.values[n], start=ident.start_value(n),
                         lower_bound=lo, upper_bound=hi, std_linear=sd, ci95_low=ci[0], ci95_high=ci[1],
                         identifiable=bool(ok), verdict=verdict))
    return rows


def feature_rows(fit) -> list[dict]:
    return [dict(target=r["target"], feature=r["feature"], unit=r["unit"], target_value=r["target_value"],
                 sigma=r["sigma"], fitted=r.get("fitted_checked", math.nan),
                 weighted_residual=r.get("weighted_residual_checked", math.nan), fitted_nlp=r["fitted_nlp"],
                 offset=r.get("offset", 0.0), verdict=r.get("verdict", "not checked")) for r in fit.residuals]


def orbit_rows(fit) -> list[dict]:
    return [dict(target=o.target, **{c: o.coefficients[c] for c in PARAM_NAMES}, L=o.L, PL=o.PL,
                 L_transient=o.L_transient, PL_transient=o.PL_transient,
                 max_floquet_modulus=o.max_floquet_modulus, stable=o.stable,
                 periodicity_residual=o.periodicity_residual, verdict=o.verdict, refine_note=o.refine_note)
            for o in fit.orbits]


def main(argv=None) -> int:
    started = time.perf_counter()
    parser = build_parser()
    args = parser.parse_args(argv)
    spec = spec_from_args(parser, args)
    conv = spec.conventions
    analysis = analysis_from_args(parser, args)  # the literal reading measures in the sine basis
    try:
        path = target_path(args.target)
        targets, model_rows = read_targets(path)
    except ValueError as err:
        parser.error(str(err))
    for t in targets:
        # the range the other studies accept, checked now: otherwise the start orbit fails on it
        # only after the NLP is built (a minute) and --out is claimed
        check_c_in(parser, t.coefficient("C_in"), f"target file {path}: C_in of target {t.name}")
    if args.quick:
        targets = targets[:1]
    points = args.profile_points if args.profile_points is not None else (3 if args.quick else 7)
    if points < 0 or points == 1:
        parser.error(f"--profile-points must be 0 (no profiles) or >= 2, got {points}")
    mesh = Collocation(n_intervals=12, degree=4) if args.quick else IdentifyOptions().collocation
    morph = spec.morphology  # --insect (default the fruit fly of Table I)
    if "f_hz" in model_rows:
        try:
            morph = morph.with_(f=model_rows["f_hz"])
        except ValueError as err:
            parser.error(f"target file {path}: f_hz: {err}")
    options = IdentifyOptions(collocation=mesh, nlp_cache=None if args.no_nlp_cache else "", analysis=analysis)
    try:
        # validates --free/--share against the targets before any output folder is claimed
        for n in args.free:
            if n not in PARAM_NAMES:
                raise ValueError(f"--free {n}: coefficients fitted per target are {', '.join(PARAM_NAMES)} "
                                 "(shared model quantities go to --share)")
        for n in args.share:
            if n not in PARAM_NAMES and n not in SHARED_QUANTITIES:
                raise ValueError(f"--share {n}: unknown; known: {', '.join(PARAM_NAMES + tuple(SHARED_QUANTITIES))}")
        if not args.free and not args.share:
            raise ValueError("nothing to fit: give --free and/or --share")
    except ValueError as err:
        parser.error(str(err))
    spec = ModelSpec(conv, morph)
    out = prepare_out(parser, args, STUDY, spec, {
        "target": str(path), "targets": [t.name for t in targets], "free": list(args.free),
        "share": list(args.share), "mesh": mesh.describe(), "profile_points": points, "f_hz": morph.f,
        "multistart": bool(args.multistart)}, analysis)
    ident = Identifier(targets, free=args.free, share=args.share, conventions=conv, morphology=morph, options=options)
    timing = {"build_s": ident.build_s}
    tic = time.perf_counter()
    attempts = []
    if args.multistart:
        fit, attempts = ident.fit_starts(ident.start_grid())
    else:
        fit = ident.fit(start="targets' coefficients")
    if not fit.success:
        raise ValueError(f"the fit did not converge ({fit.status}); give other start values in the target file "
                         "or fewer free quantities")
    timing["fit_s"] = time.perf_counter() - tic
    tic = time.perf_counter()
    idf = ident.identifiability(fit)
    timing["identifiability_s"] = time.perf_counter() - tic
    tic = time.perf_counter()
    profiles = {}
    if points:
        for n in ident.theta_names:
            profiles[n] = ident.profile(fit, n, n=points, std=idf.std[n])
    timing["profiles_s"] = time.perf_counter() - tic
    tic = time.perf_counter()

    # every result file, or (a Ctrl-C before this block) none: not this run's tables beside the
    # last run's figures and run.json
    fit_p, fit_verdict = fit.fit_quality
    with deferred_interrupt():
        write_csv(pd.DataFrame(identified_rows(ident, fit, idf, profiles), columns=IDENTIFIED_COLUMNS),
                  out / "identified.csv", index=False)
        write_csv(pd.DataFrame(feature_rows(fit), columns=FEATURE_COLUMNS), out / "features.csv", index=False)
        write_csv(pd.DataFrame(orbit_rows(fit), columns=ORBIT_COLUMNS), out / "orbits.csv", index=False)
        prow = [dict(quantity=n, value=g, chi2=c, delta_chi2=c - pr.best, status=s)
                for n, pr in profiles.items() for g, c, s in zip(pr.grid, pr.chi2, pr.status)]
        write_csv(pd.DataFrame(prow, columns=PROFILE_COLUMNS), out / "profiles.csv", index=False)
        smax = float(idf.singular_values.max()) if idf.singular_values.size else math.nan
        srow = [dict(index=i, singular_value=s, relative=s / smax if smax > 0 else math.nan,
                     direction="; ".join(f"{n}:{v:+.3f}" for n, v in zip(ident.theta_names, idf.right_vectors[:, i])))
                for i, s in enumerate(idf.singular_values[:idf.right_vectors.shape[1]])]
        write_csv(pd.DataFrame(srow, columns=SINGULAR_COLUMNS), out / "singular_values.csv", index=False)
        plot_wingbeats(fit, targets, out / "wingbeats.png")
        if profiles:
            plot_profiles(profiles, out / "profiles.png")
        timing["outputs_s"] = time.perf_counter() - tic
        extra = dict(timing=timing, target_file=str(path), targets=[t.name for t in targets], free=list(args.free),
                     share=list(args.share), mesh=mesh.describe(), f_hz=morph.f, build_s=ident.build_s,
                     nlp_cache_hit=ident.cache_hit, fit_status=fit.status, chi2=fit.chi2_checked,
                     fit_p_value=fit_p, fit_verdict=fit_verdict,
                     chi2_nlp=fit.chi2, corrections=fit.corrections, solve_s=fit.solve_s, check_s=fit.check_s,
                     values=fit.values, singular_values=idf.singular_values.tolist(), rank=idf.rank,
                     condition=idf.condition, verdicts={o.target: o.verdict for o in fit.orbits},
                     starts=[dict(start=a.start, status=a.status, chi2=a.chi2_checked, values=a.values,
                                  verdicts=[o.verdict for o in a.orbits]) for a in attempts])
        write_run_record(out, STUDY, spec=spec, analysis=analysis, solver_options=dict(tol=options.tol, max_iter=options.max_iter),
                         started=started, extra=extra)
    for r in identified_rows(ident, fit, idf, profiles):
        print(identified_line(r))
    for r in feature_rows(fit):
        print(f"  {r['target']} {r['feature']}: target {r['target_value']:.4g} +- {r['sigma']:.3g}, fitted "
              f"{r['fitted']:.4g} (residual {r['weighted_residual']:+.2f} sigma)")
    for o in fit.orbits:
        print(f"  {o.target}: {o.verdict} (max |mu| {o.max_floquet_modulus:.3f}, residual {o.periodicity_residual:.1e}, "
              f"transient L {o.L_transient:.4g} vs {o.L:.4g})")
    print(f"singular values {np.array2string(idf.singular_values, precision=3)}; fit {fit_verdict}; "
          f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_main(main))
