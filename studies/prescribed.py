"""A wingbeat with prescribed angles: the passive angles' periodic motion, or, with all three
prescribed, the torques, lift and power the motion needs (inverse dynamics).

``python -m studies.prescribed --kinematics NAME|FILE [--free ANGLE ...] [--k-s V] [--k-r V]
[--k-d V] [--c-in V] [--drive-phase DEG] [--out DIR] [--quick] [--reading NAME] [--set NAME=VALUE]
[--insect NAME]`` writes ``prescribed.csv`` (one row: L, PL, mean lift and powers, the passive
part's Floquet multipliers and periodicity, and for a Table IV column the paper's L = 1, its
category-mean PL and the power they imply, beside ours), ``wingbeat.csv`` (one wingbeat: angles,
joint torques and powers), ``wingbeat.png``, ``run.json`` and ``fingerprint.json``.

``--kinematics`` is ``table_iv:A1`` ... ``table_iv:B6`` (the paper's Table IV column, first
harmonics), ``muijres2014`` (the measured fruit-fly stroke and pitch; with ``--insect ke2021``, the
wing they were measured on, at 188.7 Hz) or a CSV of periodic samples
(``t`` in wingbeats and ``phi_deg``, ``theta_deg``, ``psi_deg`` columns; an angle without a column
is passive). ``--free psi`` makes a prescribed angle passive. The coefficients default to R3's
(Table II: k_s = 33.92, k_r = 8, k_d = 1410, C_in = 21) and, for a Table IV column, that case's
C_in; the stiffness of a prescribed angle does not act.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pandas as pd

from matplotlib.figure import Figure

from dynamics import build_model
from dynamics.prescribed import ANGLES
from ocp.interrupt import deferred_interrupt
from ocp.prescribed import drive_power, inverse_dynamics, solve_periodic
from ocp.status import Outcome, Status
from studies import audit, kinematics, paper
from studies.atomic import save_figure, write_csv
from studies.cli import analysis_from_args, check_positive, make_parser, run_main, spec_from_args
from studies.records import prepare_out, write_run_record

STUDY = "prescribed"
R3 = paper.table_ii().loc["R3"]


def paper_values(name: str, morphology) -> dict:
    """The paper's L, PL and drive power per wing for a Table IV column (NaN otherwise)."""
    if not name.startswith(kinematics.TABLE_IV_PREFIX):
        return {"L_paper": math.nan, "PL_paper": math.nan, "power_paper_W": math.nan}
    case = name[len(kinematics.TABLE_IV_PREFIX):]
    PL = paper.MEAN_PL[case[0]]
    return {"L_paper": 1.0, "PL_paper": PL, "power_paper_W": audit.paper_power(1.0, PL, morphology)}


COLUMNS = ("kinematics", "prescribed", "passive", "k_s", "k_r", "k_d", "C_in", "status", "L", "PL", "mean_lift_N",
           "input_power_W", "aero_power_W", "energy_balance", "drive_power_W", "phi_amplitude_deg",
           "theta_amplitude_deg", "psi_amplitude_deg", "peak_torque_phi_N_m", "peak_torque_theta_N_m",
           "peak_torque_psi_N_m", "max_floquet_modulus", "floquet_multipliers", "periodicity_residual",
           "L_transient", "L_paper", "PL_paper", "power_paper_W")
"""Columns of prescribed.csv (studies/data/columns.csv says each one's unit and meaning)."""


def run(model, params: dict, drive_phase: float, analysis, quick: bool) -> tuple[dict, pd.DataFrame]:
    """One prescribed wingbeat: the result row (:data:`COLUMNS` but the paper's, and the typed
    ``outcome`` whose text is the status column) and the sampled wingbeat."""
    pres = model.prescription
    row = {c: math.nan for c in COLUMNS if c != "status"}
    row.update(prescribed=" ".join(pres.angles), passive=" ".join(pres.passive) or "none", floquet_multipliers="",
               **params)
    row["drive_power_W"] = drive_power(model, params["C_in"], drive_phase) if "phi" in pres.angles else math.nan
    if not pres.passive:
        inv = inverse_dynamics(model, **params, analysis=analysis, n_samples=400 if quick else 2000)
        row.update(outcome=Outcome(Status.OK), L=inv.L, PL=inv.PL, mean_lift_N=inv.mean_lift, input_power_W=inv.mean_input_power,
                   aero_power_W=inv.mean_aero_power, energy_balance=inv.energy_balance, periodicity_residual=0.0)
        t, x, tau, lift = inv.t, np.column_stack([pres.state(tk) for tk in inv.t]), inv.joint_torque, inv.lift
    else:
        orbit = solve_periodic(model, **params, analysis=analysis, n_wingbeats=20 if quick else 40)
        row.update(outcome=orbit.outcome, L=orbit.L, PL=orbit.PL, mean_lift_N=orbit.mean_lift,
                   input_power_W=orbit.mean_input_power, aero_power_W=orbit.mean_aero_power,
                   max_floquet_modulus=orbit.max_floquet_modulus, periodicity_residual=orbit.periodicity_residual,
                   L_transient=orbit.transient.L if orbit.transient is not None else math.nan)
        if not orbit.success:
            return row, pd.DataFrame(columns=["t", *[f"{a}_deg" for a in ANGLES]])
        if orbit.mean_aero_power:
            row["energy_balance"] = (orbit.mean_input_power + orbit.mean_aero_power) / abs(orbit.mean_aero_power)
        row["floquet_multipliers"] = " ".join(f"{m:.4g}" for m in orbit.floquet.multipliers)
        t, x, tau, lift = orbit.t, orbit.x, orbit.joint_torque, orbit.lift
    for i, a in enumerate(ANGLES):
        row[f"{a}_amplitude_deg"] = float(np.degrees(0.5 * (x[i].max() - x[i].min())))
        row[f"peak_torque_{a}_N_m"] = float(np.max(np.abs(tau[i])))
    wb = pd.DataFrame({"t": t, **{f"{a}_deg": np.degrees(x[i]) for i, a in enumerate(ANGLES)},
                       **{f"torque_{a}_N_m": tau[i] for i, a in enumerate(ANGLES)}, "lift_N": lift})
    return row, wb


def plot(wb: pd.DataFrame, title: str, path):
    """The angles [deg] of one wingbeat and, where ``wb`` has ``torque_*`` columns [N m], the joint
    torques [nN m] below them (``wb``: wingbeat.csv's frame, ``t`` in wingbeats). Returns the saved figure.
    """
    torques = [c for c in wb.columns if c.startswith("torque_")]
    fig = Figure(figsize=(7, 6 if torques else 3.5))
    axes = fig.subplots(2 if torques else 1, 1, sharex=True, squeeze=False)
    ax = axes[0, 0]
    for a in ANGLES:
        ax.plot(wb.t, wb[f"{a}_deg"], label={"phi": "stroke phi", "theta": "deviation theta", "psi": "rotation psi"}[a])
    ax.set_ylabel("angle [deg]")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title, fontsize=9)
    if torques:
        ax = axes[1, 0]
        for c in torques:
            ax.plot(wb.t, wb[c] * 1e9, label=f"{c.split('_')[1]} joint")
        ax.set_ylabel("joint torque [nN m]")
        ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("t [wingbeats]")
    fig.tight_layout()
    save_figure(fig, path)
    return fig


def summary(row: dict, name: str) -> list[str]:
    lines = [f"{name}: prescribed {row['prescribed']}, passive {row['passive']}: {row['outcome']}"]
    if not row["outcome"].ok:
        return lines

    def vs(label, ours, theirs, fmt):
        if theirs != theirs:
            return f"  {label}: {ours:{fmt}}"
        return f"  {label}: ours {ours:{fmt}}, paper {theirs:{fmt}} (ours - paper {ours - theirs:+{fmt}}, " \
               f"{100 * (ours / theirs - 1):+.1f} %)"

    lines.append(vs("L", row["L"], row["L_paper"], ".4f"))
    lines.append(vs("PL [s/m]", row["PL"], row["PL_paper"], ".4f"))
    lines.append(vs("input power per wing [W]", row["input_power_W"], row["power_paper_W"], ".4g"))
    lines.append(f"  aerodynamic power {row['aero_power_W']:.4g} W (energy balance {row['energy_balance']:.1e}); "
                 f"the sinusoidal drive (C_in = {row['C_in']:g}) delivers {row['drive_power_W']:.4g} W on this stroke")
    amps = ", ".join(f"{a} {row[f'{a}_amplitude_deg']:.2f} deg" for a in ANGLES)
    lines.append(f"  amplitudes (half peak-to-peak): {amps}")
    if row["passive"] != "none":
        lines.append(f"  passive Floquet max |mu| {row['max_floquet_modulus']:.4f}; "
                     f"periodicity residual {row['periodicity_residual']:.1e}")
    return lines


def main(argv=None) -> int:
    started = time.perf_counter()
    parser = make_parser(STUDY, __doc__.splitlines()[0])
    parser.add_argument("--kinematics", required=True, metavar="NAME|FILE",
                        help="table_iv:A1..B6, muijres2014, or a CSV of periodic samples (t, phi_deg, theta_deg, psi_deg)")
    parser.add_argument("--free", action="append", default=[], choices=ANGLES, metavar="ANGLE",
                        help="make a prescribed angle passive (phi, theta or psi; repeatable)")
    for flag, default in (("--k-s", R3.k_s), ("--k-r", R3.k_r), ("--k-d", R3.k_d)):
        parser.add_argument(flag, type=float, default=float(default), help=f"default {default:g} (R3)")
    parser.add_argument("--c-in", type=float, default=None, help="default: the Table IV case's, else 21 (R3)")
    parser.add_argument("--drive-phase", type=float, default=0.0,
                        help="phase [deg] of the sinusoidal drive whose power on the stroke is reported (default 0)")
    args = parser.parse_args(argv)
    spec = spec_from_args(parser, args)
    analysis = analysis_from_args(parser, args)
    try:
        pres = kinematics.resolve(args.kinematics, analysis)
        if args.free:
            pres = pres.freeing(*dict.fromkeys(args.free))
    except ValueError as err:
        parser.error(str(err))
    if pres is None:
        parser.error("--free leaves no angle prescribed; run studies.cases for a wingbeat with every angle passive")
    name = args.kinematics
    c_in = args.c_in
    if c_in is None:
        c_in = (kinematics.table_iv_c_in(name[len(kinematics.TABLE_IV_PREFIX):])
                if name.startswith(kinematics.TABLE_IV_PREFIX) else float(R3.C_in))
    for flag, v in (("--k-s", args.k_s), ("--k-r", args.k_r), ("--k-d", args.k_d)):
        if not (math.isfinite(v) and v >= 0):
            parser.error(f"{flag} must be a finite number >= 0, got {v!r}")
    check_positive(parser, c_in, "--c-in")
    if not math.isfinite(args.drive_phase):
        parser.error(f"--drive-phase must be finite, got {args.drive_phase!r}")
    params = dict(k_s=args.k_s, k_r=args.k_r, k_d=args.k_d, C_in=c_in)
    out = prepare_out(parser, args, STUDY, spec, {"kinematics": name, "prescription": pres.to_dict(),
                                                  "params": params, "drive_phase_deg": args.drive_phase}, analysis)
    model = build_model(spec.conventions, spec.morphology, prescribed=pres)
    row, wb = run(model, params, math.radians(args.drive_phase), analysis, args.quick)
    row.update(kinematics=name, **paper_values(name, spec.morphology))
    frame = pd.DataFrame([row | {"status": str(row["outcome"])}])[list(COLUMNS)]

    # every result file, or (a Ctrl-C before this block) none: not this run's prescribed.csv
    # beside the last run's wingbeat.csv
    with deferred_interrupt():
        write_csv(frame, out / "prescribed.csv", index=False)
        write_csv(wb, out / "wingbeat.csv", index=False)
        plot(wb, f"{name}: prescribed {row['prescribed']}", out / "wingbeat.png")
        written = write_run_record(out, STUDY, spec=spec, analysis=analysis, started=started,
                                   extra={"kinematics": name, "prescription": pres.to_dict()})
    print("\n".join(summary(row, name)))
    print(f"wrote {', '.join(str(out / n) for n in written)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_main(main))
