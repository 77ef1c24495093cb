"""The passive pitch against evidence from outside the paper: a peer model reproduced, the measured
fruit fly, the paper's own kinematics, and R3 with its stroke prescribed.

``python -m studies.validate [--out DIR] [--quick] [--force]`` writes ``validation.csv`` (every
comparison, one row each, ``table`` says which; the measured fruit fly twice, deviation held at 0
and the measured deviation prescribed), ``scan.csv`` (the passive pitch against hinge stiffness of
every form, both ways), ``validation.md`` (the tables and what they say), ``fig_peer.png``
(Ke et al.'s Fig. 6a and ours), ``fig_scan.png`` (pitch amplitude against hinge stiffness, with
the measured one), ``fig_measured.png`` (one wingbeat: the measured pitch and each calibrated
form's), ``run.json`` and ``fingerprint.json``. The computations are ``studies.validation``; the
sources are ``studies/data/ke2021`` (``studies.validation_data``).

The model forms compared are fixed by the study (``studies.validation.forms``): ``--reading``,
``--set`` and ``--insect`` are refused here, since each comparison sets its own wing and terms.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pandas as pd

from dynamics import Conventions, insects
from dynamics.spec import ModelSpec
from ocp.interrupt import deferred_interrupt
from ocp.parallel.workers import SideBySide, default_workers
from studies import validation as v
from studies import validation_data as vd
from studies.atomic import atomic_write_text, write_csv
from studies.cli import make_parser, run_main
from studies.plots.validate import plot_measured, plot_peer, plot_scan
from studies.records import prepare_out, write_run_record

STUDY = "validate"
COLUMNS = ("table", "quantity", "axis", "form", "added_mass", "rotational_coefficient", "case", "status",
           "k_h_uN_um", "ours", "reference", "ours_minus_reference", "within_tolerance", "tolerance",
           "A_psi1_deg_ours", "A_psi1_deg_measured", "delta_psi_deg_ours", "delta_psi_deg_measured",
           "mean_lead_deg_ours", "mean_lead_deg_measured", "dorsal_lead_deg_ours", "dorsal_lead_deg_measured",
           "ventral_lead_deg_ours", "ventral_lead_deg_measured", "mean_lead_error_deg", "reversal_error_deg",
           "timing_within_tolerance", "timing_rms_error_deg", "added_mass_lift_fraction", "added_mass_power_W",
           "max_floquet_modulus", "L_ours", "L_paper", "PL_ours", "PL_paper",
           "input_power_W_ours", "power_paper_W", "aero_power_W_ours", "rotation_amp_deg_ours",
           "rotation_amp_deg_paper", "deviation_max_deg_ours", "deviation_max_deg_paper")
"""Columns of validation.csv (studies/data/columns.csv says each one's unit and meaning)."""


def supported(rows: list[dict], axis: str) -> list[dict]:
    """The measurement rows on ``axis`` whose pitch-reversal timing (mean lead) is within
    :data:`studies.validation.TIMING_TOL_DEG` of the measured, best first."""
    ok = [r for r in rows if r.get("axis") == axis and r["outcome"].ok
          and abs(r["mean_lead_error_deg"]) <= v.TIMING_TOL_DEG]
    return sorted(ok, key=lambda r: abs(r["mean_lead_error_deg"]))


def _fmt(x, spec=".2f"):
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def ranked_by_timing(rows: list[dict], axis: str) -> list[dict]:
    """The calibrated measurement rows on ``axis``, by ``timing_rms_error_deg``, smallest first."""
    return sorted((r for r in rows if r.get("axis") == axis and r["outcome"].ok),
                  key=lambda r: r["timing_rms_error_deg"])


def _measurement_table(meas) -> list[str]:
    """The markdown table of :func:`studies.validation.against_measurement`'s rows, then the ranking."""
    lines = ["| axis | form | k_h [uN um/rad] | delta_psi ours | mean lead ours | dorsal / ventral ours | "
             "timing rms error | added-mass share of mean lift | added-mass mean power [W] | mean lead within 5 deg |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in meas:
        if not r["outcome"].ok:
            lines.append(f"| {r['axis']} | {r['form']} | {r['outcome']} | | | | | | | no |")
            continue
        lines.append(f"| {r['axis']} | {r['form']} | {r['k_h_uN_um']:.0f} | {r['delta_psi_deg_ours']:.1f} | "
                     f"{r['mean_lead_deg_ours']:+.1f} | {r['dorsal_lead_deg_ours']:+.1f} / {r['ventral_lead_deg_ours']:+.1f}"
                     f" | {r['timing_rms_error_deg']:.1f} | {r['added_mass_lift_fraction']:+.1%} | "
                     f"{r['added_mass_power_W']:+.2e} | "
                     f"{'yes' if abs(r['mean_lead_error_deg']) <= v.TIMING_TOL_DEG else 'no'} |")
    ranked = ranked_by_timing(meas, v.AXES[1][0])
    lines += ["", "The timing rms error is the root mean square of the dorsal-reversal, ventral-reversal and "
              "first-harmonic (delta_psi) errors against the measured. Ranked by it (leading-edge axis, smallest "
              "first): " + ("; ".join(f"{r['form']} ({r['timing_rms_error_deg']:.1f} deg)" for r in ranked) or "none")
              + ". The added mass's share of the mean lift and its mean aerodynamic power (per wing; negative: taken "
              "from the wing) are over the calibrated periodic wingbeat: Kirchhoff's force is the rate of the air's "
              "impulse and its power is minus the rate of the air's kinetic energy, so both vanish over a period for it "
              "(to the solver's accuracy); a nonzero mean is what a form that is not an inertia adds."]
    return lines


def report(peer, meas, paper_rows, r3, default_label: str, meas_dev=()) -> str:
    lines = ["# Validation of the passive pitch", "",
             "Written by `python -m studies.validate` (the numbers below are this run's). Sources: "
             f"{vd.CITATION}; the numbers are package data in `studies/data/ke2021/`, each with its file and variable.",
             "", "## 1. The peer reproduced", "",
             "Our model configured like Ke et al. 2021 (`studies.validation.peer_conventions`: added mass from the "
             "pitch-axis point's acceleration, rotational force of coefficient -C_R/2 at the translational resultant, "
             "no gravity; their wing with the pitch axis where their code puts it, `--insect ke2021_as_coded`), "
             "driven by the measured stroke, against their peak pitch (their state's maximum; their 70.67 deg comment "
             "is stale, their saved run of the same script peaks at 70.43 deg):", "",
             "| quantity | k_h [uN um/rad] | ours [deg] | theirs [deg] | ours - theirs | within 2 deg |",
             "|---|---|---|---|---|---|"]
    for r in peer:
        lines.append(f"| {r['quantity']} | {r['k_h_uN_um']:.0f} | {_fmt(r['ours'])} | {r['reference']:.2f} | "
                     f"{_fmt(r['ours_minus_reference'], '+.2f')} | {'yes' if r['within_tolerance'] else 'NO'} |")
    worst = max(abs(r["ours_minus_reference"]) for r in peer)
    lines += ["", f"Largest difference {worst:.2f} deg. What remains is the rotational damping: their chord integral "
              "`(y1^4 + y0^4)/4` assumes the axis on the chord, where their code's axis is off it at 43 of 201 "
              "stations; ours integrates `|z| z^2` exactly (0.1322 against their 0.1402 mean chords^4).", "",
              "## 2. Against the measured fruit fly", "",
              "Ke et al.'s wing (188.7 Hz, the measured stroke prescribed, deviation 0, the pitch passive). For each "
              "form the hinge stiffness is calibrated so that the pitch's first harmonic has the measured amplitude "
              f"({meas[0]['A_psi1_deg_measured']:.2f} deg; among stable orbits from rest, the crossing nearest Ke "
              "et al.'s 2281 uN um/rad). Then the pitch's first-harmonic phase against the stroke's (delta_psi, sine "
              "basis) and the lead of pitch reversal (psi = 0) over stroke reversal (dphi = 0), in degrees of the "
              "wingbeat (positive: the wing rotates before the stroke reverses), against the measured: "
              f"delta_psi {meas[0]['delta_psi_deg_measured']:.1f} deg, lead {meas[0]['mean_lead_deg_measured']:+.2f} deg "
              f"on average (dorsal {meas[0]['dorsal_lead_deg_measured']:+.2f}, ventral "
              f"{meas[0]['ventral_lead_deg_measured']:+.2f}).", ""]
    lines += _measurement_table(meas)
    le_axis = v.AXES[1][0]
    good = supported(meas, le_axis)
    lines += ["", "On the axis Ke et al. publish (the root-tip line, 0.26-0.45 chords behind the leading edge over "
              "most of the span) no form reaches the measured amplitude with a stable orbit: the centre of pressure "
              "lies ahead of that axis at moderate angles of attack, the translational moment holds the wing near "
              "90 deg, and softer hinges let it turn over. On the leading-edge axis (the paper's, and our model's) "
              "every form but Kirchhoff's with the thin-airfoil coefficient reaches it.", "",
              "Forms whose pitch reversal is within 5 deg of the measured (mean lead, leading-edge axis): "
              + (", ".join(f"{r['form']} ({r['mean_lead_error_deg']:+.1f} deg)" for r in good) or "none") + ".",
              f"The current default ({default_label}): "
              + _default_verdict(meas, le_axis, default_label), ""]
    if meas_dev:
        dev = vd.measured_deviation()
        good_dev = supported(meas_dev, le_axis)
        lines += ["## 2b. Against the measured fruit fly, measured deviation prescribed", "",
                  "As section 2, with the measured deviation of the same wingbeat prescribed as well (the free-flight "
                  f"fits of {vd.DEVIATION_SOURCE}; its stroke and pitch are those of section 2; 8 harmonics, "
                  f"{math.degrees(dev.constant):+.2f} deg mean, from {math.degrees(min(dev(_grid()))):+.1f} to "
                  f"{math.degrees(max(dev(_grid()))):+.1f} deg, positive with the tip above the stroke plane). The "
                  "stiffness is calibrated anew for each form; only the leading-edge axis is run "
                  "(`studies.validation.DEVIATION_AXES`).", ""]
        lines += _measurement_table(meas_dev)
        lines += ["", "Forms whose pitch reversal is within 5 deg of the measured (mean lead, leading-edge axis): "
                  + (", ".join(f"{r['form']} ({r['mean_lead_error_deg']:+.1f} deg)" for r in good_dev) or "none") + ".",
                  f"The current default ({default_label}): " + _default_verdict(meas_dev, le_axis, default_label), ""]
    lines += ["## 3. The paper's kinematics prescribed", "",
              "Table IV's twelve columns as first harmonics (cosine basis), every angle prescribed, on the paper's "
              "wing: inverse dynamics. The paper reports L = 1 (its active lift constraint) and the category mean PL "
              "for every case, so its power per wing is (weight / 2) / PL.", "",
              "| form | L ours (A1-B6) | PL ours [s/m] | PL paper | input power ours / paper |", "|---|---|---|---|---|"]
    df = pd.DataFrame(paper_rows)
    for form, g in df.groupby("form", sort=False):
        lines.append(f"| {form} | {g.L_ours.min():.3f}-{g.L_ours.max():.3f} | {g.PL_ours.min():.3f}-{g.PL_ours.max():.3f} "
                     f"| {g.PL_paper.min():.4f}-{g.PL_paper.max():.4f} | "
                     f"{(g.input_power_W_ours / g.power_paper_W).min():.2f}-{(g.input_power_W_ours / g.power_paper_W).max():.2f} |")
    lines += ["", "## 4. R3 with its stroke prescribed", "",
              "R3's coefficients (Table II), the stroke prescribed at the paper's 72.2 deg (first harmonic), deviation "
              "and rotation passive:", "",
              "| form | rotation amplitude ours [deg] | paper | max deviation ours [deg] | paper | L ours | paper |",
              "|---|---|---|---|---|---|---|"]
    for r in r3:
        lines.append(f"| {r['form']} | {_fmt(r['rotation_amp_deg_ours'], '.1f')} | {r['rotation_amp_deg_paper']:.1f} | "
                     f"{_fmt(r['deviation_max_deg_ours'], '.1f')} | {r['deviation_max_deg_paper']:.1f} | "
                     f"{_fmt(r['L_ours'], '.2f')} | {r['L_paper']:.2f} |")
    return "\n".join(lines) + "\n"


def _grid(n: int = 400):
    """``n`` phases of one wingbeat [wingbeats]."""
    return np.arange(n) / n


def _default_verdict(meas, axis, label) -> str:
    d = Conventions()
    for r in meas:
        if r.get("axis") == axis and r.get("added_mass") == d.added_mass \
                and r.get("rotational_coefficient") == d.rotational_coefficient:
            if not r["outcome"].ok:
                return f"not calibrated ({r['outcome']})."
            return (f"mean lead error {r['mean_lead_error_deg']:+.1f} deg, delta_psi "
                    f"{r['delta_psi_deg_ours'] - r['delta_psi_deg_measured']:+.1f} deg from the measured.")
    return "not among the forms compared."


def _no_object():
    """The object a worker of :func:`measurements` holds: none (its calls need nothing built)."""
    return None


def _measurement_call(_, quick: bool, deviation: bool, keep_orbits: bool):
    """One of :func:`measurements`' calls: :func:`studies.validation.against_measurement`, its orbits
    dropped unless ``keep_orbits`` (they do not travel back from a worker)."""
    rows, orbits, scans = v.against_measurement(quick, deviation=deviation,
                                                axes=v.DEVIATION_AXES if deviation else None)
    return rows, (orbits if keep_orbits else {}), scans


def measurements(quick: bool, n_processes: int):
    """The measured-fruit-fly comparison with the deviation held at 0 (rows, orbits, scans) and with
    the measured deviation prescribed (rows, scans), side by side in ``n_processes`` processes
    (``ocp.parallel.workers.SideBySide``: the second in a spawned worker when there is one). The
    calls are deterministic and run with one BLAS thread wherever they run, so the results do not
    depend on ``n_processes``."""
    side = SideBySide(None, _no_object, (), n_processes)
    try:
        (dev_rows, _, dev_scans), (rows, orbits, scans) = side.run(
            [(_measurement_call, (quick, True, False)), (_measurement_call, (quick, False, True))])
    finally:
        side.close()
    return rows, orbits, scans, dev_rows, dev_scans


def main(argv=None) -> int:
    started = time.perf_counter()
    parser = make_parser(STUDY, __doc__.splitlines()[0])
    args = parser.parse_args(argv)
    if args.set or args.reading != "paper-implied" or args.insect != insects.DEFAULT:
        parser.error("studies.validate sets each comparison's wing and terms itself; --reading, --set and --insect "
                     "do not apply")
    spec = ModelSpec()
    out = prepare_out(parser, args, STUDY, spec, {"forms": [dict(f) for _, f in v.forms()],
                                                  "peer": v.peer_conventions().as_dict()})
    tic = time.perf_counter()
    peer = v.peer_reproduction(args.quick)
    print(f"peer reproduced ({time.perf_counter() - tic:.0f} s): largest difference "
          f"{max(abs(r['ours_minus_reference']) for r in peer):.2f} deg over {len(peer)} points")
    # the two measurement comparisons are independent: side by side when a second core is there
    meas, orbits, scans, meas_dev, scans_dev = measurements(args.quick, min(2, default_workers()))
    print(f"against the measurement ({time.perf_counter() - tic:.0f} s): {sum(r['outcome'].ok for r in meas)} of "
          f"{len(meas)} forms calibrated with the deviation at 0, {sum(r['outcome'].ok for r in meas_dev)} of "
          f"{len(meas_dev)} with the measured deviation prescribed")
    paper_rows = v.paper_kinematics(args.quick)
    r3 = v.r3_prescribed(args.quick)
    print(f"paper kinematics and R3 ({time.perf_counter() - tic:.0f} s)")
    rows = [dict.fromkeys(COLUMNS, math.nan) | r | {"status": str(r["outcome"])}
            for r in peer + meas + meas_dev + paper_rows + r3]
    frame = pd.DataFrame(rows)

    # every result file, or (a Ctrl-C before this block) none: not this run's validation.csv
    # beside the last run's validation.md
    with deferred_interrupt():
        write_csv(frame[list(COLUMNS)], out / "validation.csv", index=False)
        write_csv(pd.DataFrame(scans + scans_dev), out / "scan.csv", index=False)
        d = Conventions()
        label = f"added_mass = {d.added_mass}, rotational_coefficient = {d.rotational_coefficient}"
        text = report(peer, meas, paper_rows, r3, label, meas_dev)
        atomic_write_text(out / "validation.md", text)
        plot_peer(peer, out / "fig_peer.png")
        plot_scan(scans, meas[0]["A_psi1_deg_measured"], out / "fig_scan.png")
        plot_measured(orbits, out / "fig_measured.png")
        written = write_run_record(out, STUDY, spec=spec, started=started,
                                   extra={"peer": v.peer_conventions().as_dict()})
    good = supported(meas, v.AXES[1][0])
    print("forms within 5 deg of the measured pitch reversal (leading-edge axis): "
          + (", ".join(f"{r['form']} ({r['mean_lead_error_deg']:+.1f})" for r in good) or "none"))
    print(f"the default ({label}): {_default_verdict(meas, v.AXES[1][0], label)}")
    for name, rows_ in (("deviation 0", meas), ("measured deviation", meas_dev)):
        ranked = ranked_by_timing(rows_, v.AXES[1][0])
        print(f"ranked by timing rms error ({name}, leading-edge axis): "
              + ", ".join(f"{r['form']} ({r['timing_rms_error_deg']:.1f})" for r in ranked))
    print(f"wrote {', '.join(str(out / n) for n in written)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_main(main))
