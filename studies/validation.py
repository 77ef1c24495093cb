"""The passive pitch against evidence from outside the paper (``studies.validate``).

Four comparisons, each a function returning one table (rows of dicts):

- :func:`peer_reproduction`: our model configured like Ke et al. 2021 (their terms, their wing
  and pitch axis as their code places them, their hinge stiffness), driven by the measured
  stroke, against their reported peak pitch and their Fig. 6a (peak pitch against hinge
  stiffness). This checks that the machinery expresses their model.
- :func:`against_measurement`: for every pitch form (:data:`FORMS`: added mass none / with its
  Munk moment / without it, times the rotational-force coefficient of thin-airfoil theory or
  Ke et al.'s fitted constant), on the fruit-fly wing of Ke et al. with its pitch axis where the
  planform puts it (the root-tip line), the hinge stiffness calibrated so that the passive
  pitch's first harmonic has the measured amplitude; then the predicted pitch phase and the
  timing of pitch reversal relative to stroke reversal against the measured ones (Muijres et
  al. 2014), and what the form's added mass adds to the calibrated wingbeat's mean lift and
  aerodynamic power (:func:`added_mass_share`). The deviation is held at 0 (Ke et al. have
  none), or with ``deviation=True`` it is the measured one (``studies.validation_data``).
- :func:`paper_kinematics`: Table IV's twelve columns prescribed (first harmonics), every angle
  prescribed, for each form on the paper's wing (Table I): L, PL and power against the paper's.
- :func:`r3_prescribed`: R3's coefficients with the stroke prescribed at the paper's 72.2 deg:
  rotation amplitude and maximum deviation against the paper's 64.0 and 7.9 deg, for each form.
"""
from __future__ import annotations

import math

import numpy as np

from dynamics import Conventions, build_model, insects
from dynamics.equations import PARAM_NAMES
from dynamics.prescribed import AngleSeries, Prescription
from ocp.fourier import wrap_deg
from ocp.prescribed import PrescribedPeriodic, calibrate_stiffness, inverse_dynamics, solve_periodic
from ocp.status import Outcome, Status
from ocp.timing import first_harmonic, reversal_lead
from studies import audit, kinematics, paper
from studies import validation_data as vd

PEER_INSECT = "ke2021_as_coded"
"""Ke et al.'s wing with the pitch axis where their code puts it (``dynamics/data/insects.csv``)."""
MEASURED_INSECT = "ke2021"
"""Ke et al.'s wing with the pitch axis on the root-tip line, as the planform places it."""
TIMING_TOL_DEG = 5.0
"""A form predicts the measured timing when its pitch-reversal lead is within this of the measured [deg of cycle]."""
PEER_TOL_DEG = 2.0
"""The peer is reproduced when our peak pitch is within this of theirs [deg]."""


def peer_rotational_coefficient() -> float:
    """Ke et al.'s C_R with their factor 1/2 rho, in our normalisation (C_rot rho |U| w c^2): C_R / 2 (0.775)."""
    return vd.value("C_R") / 2


def forms() -> tuple:
    """The pitch forms compared: ``(label, {Conventions field: value})``.

    Added mass: none, Kirchhoff's (with the strips' Munk moment), Sane & Dickinson's (without
    it) and Ke et al.'s (from the pitch-axis point's acceleration); times the rotational-force
    coefficient of thin-airfoil theory or Ke et al.'s fitted magnitude 0.775 (with the physical
    sign: the force opposes the normal velocity of three-quarter chord).
    """
    c_peer = peer_rotational_coefficient()
    out = []
    for am, am_label in (("none", "no added mass"), ("flat_plate", "added mass with Munk"),
                         ("flat_plate_no_munk", "added mass without Munk"),
                         ("flat_plate_axis_acceleration", "added mass from the axis point")):
        for c, c_label in (("thin_airfoil", "C_rot thin airfoil"), (c_peer, f"C_rot {c_peer:g}")):
            out.append((f"{am_label}, {c_label}", {"added_mass": am, "rotational_coefficient": c}))
    return tuple(out)


def peer_conventions() -> Conventions:
    """Ke et al.'s terms written in our frame (``tests/studies/_ke2021_reference.py`` is their
    equation as written; ``tests/studies/test_validation.py`` compares every term with it):

    - added mass from the pitch-axis point's acceleration (``flat_plate_axis_acceleration``);
    - the rotational force of coefficient ``-C_R / 2`` at the translational force's resultant:
      their moment ``-C_R/2 rho psi' |U| Y_cp ...`` opposes the pitch rate wherever their centre of
      pressure lies ahead of their axis, which is a force of the other sign than ours;
    - no gravity (their ODE has none).
    """
    return Conventions(added_mass="flat_plate_axis_acceleration", rotational_coefficient=-peer_rotational_coefficient(),
                       rotational_force_point="translational_resultant", include_gravity=False)


def measured_pitch_model(conv: Conventions, insect: str):
    """The model with the measured stroke prescribed, deviation held at 0 and the pitch passive."""
    return build_model(conv, insects.get(insect), prescribed=vd.measured_prescription(free_pitch=True))



def _pitch_orbit(orbits: PrescribedPeriodic, k_h: float):
    """The passive pitch's orbit at the hinge stiffness ``k_h`` [N m/rad] (no drive, no other spring)."""
    return orbits.solve(k_s=0.0, k_r=k_h / orbits.model.morphology.torque_scale, k_d=0.0, C_in=0.0)


def peak_pitch(orbit) -> float:
    """max psi over the orbit [deg] (Ke et al.'s ``psi_max``: their state is our psi)."""
    return float(np.degrees(orbit.x[2].max()))


def peer_reproduction(quick: bool = False) -> list[dict]:
    """Our peak pitch against Ke et al.'s: their reference run and their Fig. 6a (module docstring)."""
    orbits = PrescribedPeriodic(measured_pitch_model(peer_conventions(), PEER_INSECT), n_wingbeats=20 if quick else 40)
    rows = []
    k_ref = vd.hinge_stiffness()
    orbit = _pitch_orbit(orbits, k_ref)
    for what, theirs in (("peak pitch, reported (their comment)", vd.reported_peak_pitch()),
                         ("peak pitch, their saved run", vd.value("psi_max_saved_run"))):
        rows.append(_peer_row(what, k_ref, theirs, orbit))
    k, psi = vd.fig6a()
    picks = range(0, k.size, 4) if quick else range(k.size)
    for i in picks:
        rows.append(_peer_row(f"Fig. 6a point {i + 1}", k[i], psi[i], _pitch_orbit(orbits, k[i])))
    return rows


def _peer_row(what, k_h, theirs, orbit) -> dict:
    ours = peak_pitch(orbit) if orbit.success else math.nan
    return {"table": "peer", "quantity": what, "form": "Ke et al. 2021 as coded", "k_h_uN_um": k_h * 1e12,
            "ours": ours, "reference": theirs, "ours_minus_reference": ours - theirs,
            "within_tolerance": bool(abs(ours - theirs) <= PEER_TOL_DEG), "tolerance": PEER_TOL_DEG,
            "outcome": orbit.outcome}


def measured_timing(n: int = 400) -> dict:
    """The measured wingbeat's first pitch harmonic and reversal leads (:func:`ocp.timing.reversal_lead`)."""
    m = vd.measured_series()
    t = np.arange(n) / n
    lead = reversal_lead(t, np.degrees(m["phi"](t)), np.degrees(m["psi"](t)), period=1.0)
    return {"A_psi1_deg": lead.psi_amp, "delta_psi_deg": lead.delta_psi_deg, "mean_lead_deg": lead.mean_lead_deg,
            "dorsal_lead_deg": lead.dorsal_lead_deg, "ventral_lead_deg": lead.ventral_lead_deg}


def _orbit_timing(orbit) -> dict:
    t, x = orbit.t[:-1], orbit.x[:, :-1]
    lead = reversal_lead(t, np.degrees(x[0]), np.degrees(x[2]), period=1.0)
    return {"A_psi1_deg": lead.psi_amp, "delta_psi_deg": lead.delta_psi_deg, "mean_lead_deg": lead.mean_lead_deg,
            "dorsal_lead_deg": lead.dorsal_lead_deg, "ventral_lead_deg": lead.ventral_lead_deg}


def _psi_amplitude(orbit) -> float:
    return first_harmonic(orbit.t[:-1], np.degrees(orbit.x[2, :-1]), 1.0)[1]


AXES = (("as published (root-tip line)", MEASURED_INSECT), ("leading edge (x0 = 0)", None))
"""The pitch axes of Ke et al.'s wing compared with the measurement: the root-tip line their paper
names, and the leading edge, the paper's (and our default's) axis."""
SCAN_UN_UM = (30.0, 60.0, 120.0, 250.0, 500.0, 1000.0, 2000.0, 4000.0, 8000.0, 16000.0)
"""Hinge stiffnesses scanned before calibrating [uN um/rad] (Ke et al.'s is 2281)."""


def leading_edge_wing():
    """Ke et al.'s wing (its chord, R, r0, mass, f) pitching about its leading edge: mass properties
    of a flat plate of that planform (``Morphology.from_planform``; their inertias are about their
    own axis)."""
    from dynamics import Morphology

    base = insects.get(MEASURED_INSECT)
    density = 1200.0
    return Morphology.from_planform(R=base.R, c_bar=base.c_bar, r1_hat=base.r1_hat, r2_hat=base.r2_hat,
                                    thickness=base.m_w / (density * base.R * base.c_bar), density=density,
                                    m_body=base.m_body, f=base.f, r0=base.r0, planform="ke2021_chord",
                                    x0_hat=0.0, source=f"{vd.CITATION}; flat plate about the leading edge")


def _measured_model(conv: Conventions, insect, deviation: bool = False):
    morph = insects.get(insect) if insect else leading_edge_wing()
    return build_model(conv, morph, prescribed=vd.measured_prescription(free_pitch=True, deviation=deviation))


def added_mass_share(model, orbit) -> dict:
    """What the model's added mass adds over one wingbeat of ``orbit`` (periodic, uniform grid).

    The loads are additive and the circulatory ones depend on the state alone, so the added
    mass's lift and aerodynamic power at each sample are the model's minus those of the same model
    without added mass (``added_mass = "none"``, same wing, terms and prescription) at the same
    state. Kirchhoff's load is the rate of the air's impulse and its power is minus the rate of the
    air's kinetic energy, so over a periodic wingbeat both means vanish; a form that is not an
    inertia can leave a mean.

    Returns
    -------
    dict
        ``added_mass_lift_fraction`` [-]: the added mass's mean lift over the mean total lift;
        ``added_mass_power_W`` [W]: its mean aerodynamic power on the simulated wing (< 0: taken
        from the wing).
    """
    conv = model.conventions
    if conv.added_mass == "none":
        return {"added_mass_lift_fraction": 0.0, "added_mass_power_W": 0.0}
    bare = build_model(conv.with_(added_mass="none"), model.morphology, prescribed=model.prescription)
    t, x = orbit.t[:-1], orbit.x[:, :-1]  # one period, the end point excluded
    p = [orbit.params[k] for k in PARAM_NAMES]
    full, without = (m.outputs.map(t.size)(x, t, p) for m in (model, bare))
    i_lift, i_power = (model.outputs.name_out().index(n) for n in ("lift", "aero_power"))
    lift, lift_am = np.array(full[i_lift]).ravel(), np.array(full[i_lift] - without[i_lift]).ravel()
    power_am = np.array(full[i_power] - without[i_power]).ravel()
    return {"added_mass_lift_fraction": float(lift_am.mean() / lift.mean()),
            "added_mass_power_W": float(power_am.mean())}


def timing_rms_error(pred: dict, meas: dict) -> float:
    """Root mean square [deg] of the three timing errors against the measured: the dorsal and the
    ventral reversal leads and the first pitch harmonic's phase (delta_psi, wrapped to +-180 deg)."""
    errs = (pred["dorsal_lead_deg"] - meas["dorsal_lead_deg"], pred["ventral_lead_deg"] - meas["ventral_lead_deg"],
            wrap_deg(pred["delta_psi_deg"] - meas["delta_psi_deg"]))
    return math.sqrt(sum(e * e for e in errs) / len(errs))


def stiffness_scan(orbits: PrescribedPeriodic, grid_uN_um=SCAN_UN_UM) -> list:
    """``(k_h [N m/rad], orbit)`` of the passive pitch from rest at each hinge stiffness of the grid."""
    return [(k * 1e-12, _pitch_orbit(orbits, k * 1e-12)) for k in grid_uN_um]


def calibrate_on_scan(orbits: PrescribedPeriodic, scan, target: float):
    """The hinge stiffness whose stable orbit has the first pitch harmonic ``target`` [deg], and that orbit.

    Amplitude is not monotonic in the stiffness everywhere (resonance, and distinct orbits reached
    from rest), so the scan's neighbours of stable orbits that bracket the target are candidates;
    the one nearest (in log) Ke et al.'s published hinge stiffness is refined
    (:func:`ocp.prescribed.calibrate_stiffness`). None when no bracket exists or the refinement fails
    (the reason is returned instead of the orbit).
    """
    k_pub = vd.hinge_stiffness()
    ok = [(k, o, _psi_amplitude(o) - target) for k, o in scan if o.success and o.max_floquet_modulus < 1]
    pairs = [(a, b) for a, b in zip(ok, ok[1:]) if a[2] * b[2] < 0]
    if not pairs:
        amps = [a + target for _, _, a in ok]
        return None, (f"no hinge stiffness in {scan[0][0] * 1e12:g}..{scan[-1][0] * 1e12:g} uN um/rad gives a stable "
                      f"orbit of the measured amplitude (stable orbits' amplitudes "
                      f"{min(amps):.1f}..{max(amps):.1f} deg)" if amps else "no stable orbit in the scan")
    a, b = min(pairs, key=lambda ab: abs(math.log(math.sqrt(ab[0][0] * ab[1][0]) / k_pub)))
    scale = orbits.model.morphology.torque_scale
    try:
        k_r, orbit = calibrate_stiffness(orbits, dict(k_s=0.0, k_r=1.0, k_d=0.0, C_in=0.0), "k_r", _psi_amplitude,
                                         target, (a[0] / scale, b[0] / scale), rtol=1e-4, ftol=1e-2)
    except ValueError as err:
        return None, str(err)
    return k_r * scale, orbit


MEASUREMENT_TABLES = {False: "measurement", True: "measurement_deviation"}
"""The ``table`` of :func:`against_measurement`'s rows: deviation held at 0, or the measured one prescribed."""
DEVIATION_AXES = AXES[1:]
"""The axes of the comparison with the measured deviation prescribed: the leading edge only. On the
root-tip line no form reaches the measured amplitude with the deviation at 0, and its scans would
double the study's time."""


def against_measurement(quick: bool = False, deviation: bool = False,
                        axes=None) -> tuple[list[dict], dict, list[dict]]:
    """Each form on each axis (:data:`AXES`) calibrated to the measured pitch amplitude; its timing
    against the measured and its added mass's mean lift and power (:func:`added_mass_share`). The
    measured stroke is prescribed, the deviation held at 0 or, with ``deviation``, the measured one
    prescribed too. ``axes``: a subset of :data:`AXES` (default all, the leading edge only when
    ``quick``). Returns the rows (``table`` :data:`MEASUREMENT_TABLES`), ``(axis, form) -> orbit`` and
    the scan's rows."""
    meas = measured_timing()
    solve = dict(n_wingbeats=20 if quick else 30)
    grid = SCAN_UN_UM[::3] if quick else SCAN_UN_UM
    table = MEASUREMENT_TABLES[deviation]
    rows, orbits, scans = [], {}, []
    axes = (AXES[1:] if quick else AXES) if axes is None else axes
    for axis, insect in axes:
        for label, changes in (forms()[1::3] if quick else forms()):  # quick: the default's form among them
            built = _measured_model(Conventions(**changes), insect, deviation)
            model = PrescribedPeriodic(built, **solve)
            scan = stiffness_scan(model, grid)
            for k, o in scan:
                scans.append({"table": "scan", "deviation": "measured" if deviation else "0", "axis": axis,
                              "form": label, "k_h_uN_um": k * 1e12, "status": o.status,
                              "A_psi1_deg_ours": _psi_amplitude(o) if o.success else math.nan,
                              "max_floquet_modulus": o.max_floquet_modulus})
            row = {"table": table, "axis": axis, "form": label, **changes,
                   **{f"{key}_measured": v for key, v in meas.items()}}
            k_h, orbit = calibrate_on_scan(model, scan, meas["A_psi1_deg"])
            if k_h is None:
                row.update(outcome=Outcome(Status.NOT_REACHED, orbit), timing_within_tolerance=False)
                rows.append(row)
                continue
            orbits[(axis, label)] = orbit
            pred = _orbit_timing(orbit)
            row.update(outcome=orbit.outcome, k_h_uN_um=k_h * 1e12, max_floquet_modulus=orbit.max_floquet_modulus,
                       **{f"{key}_ours": v for key, v in pred.items()})
            row["mean_lead_error_deg"] = pred["mean_lead_deg"] - meas["mean_lead_deg"]
            row["reversal_error_deg"] = max(abs(pred["dorsal_lead_deg"] - meas["dorsal_lead_deg"]),
                                            abs(pred["ventral_lead_deg"] - meas["ventral_lead_deg"]))
            row["timing_within_tolerance"] = bool(row["reversal_error_deg"] <= TIMING_TOL_DEG)
            row["timing_rms_error_deg"] = timing_rms_error(pred, meas)
            row.update(added_mass_share(built, orbit))
            rows.append(row)
    return rows, orbits, scans


def paper_kinematics(quick: bool = False) -> list[dict]:
    """Table IV's columns prescribed (first harmonics) on the paper's wing, for each form."""
    cases = kinematics.table_iv_cases()
    if quick:
        cases = cases[2:3] + cases[8:9]
    rows = []
    for label, changes in forms():
        conv = Conventions(**changes)
        for case in cases:
            model = build_model(conv, prescribed=kinematics.table_iv(case))
            inv = inverse_dynamics(model, n_samples=400 if quick else 1000)
            PL_paper = paper.MEAN_PL[case[0]]
            rows.append({"table": "paper_kinematics", "form": label, **changes, "case": case,
                         "L_ours": inv.L, "L_paper": 1.0, "PL_ours": inv.PL, "PL_paper": PL_paper,
                         "input_power_W_ours": inv.mean_input_power,
                         "power_paper_W": audit.paper_power(1.0, PL_paper, model.morphology),
                         "aero_power_W_ours": inv.mean_aero_power, "outcome": Outcome(Status.OK)})
    return rows


def r3_prescribed(quick: bool = False) -> list[dict]:
    """R3 with the stroke prescribed at the paper's amplitude, deviation and rotation passive, for each form."""
    r3 = paper.table_ii().loc["R3"]
    amp = math.radians(paper.R3_KINEMATICS["stroke_amp_deg"])
    pres = Prescription.fourier(source="R3's stroke amplitude (Section III), first harmonic",
                                phi=AngleSeries.harmonic(0.0, amp, 0.0))
    rows = []
    for label, changes in forms():
        model = build_model(Conventions(**changes), prescribed=pres)
        orbit = solve_periodic(model, k_s=r3.k_s, k_r=r3.k_r, k_d=r3.k_d, C_in=r3.C_in,
                               n_wingbeats=20 if quick else 40)
        ok = orbit.success
        rows.append({"table": "r3", "form": label, **changes, "outcome": orbit.outcome,
                     "rotation_amp_deg_ours": float(np.degrees(0.5 * np.ptp(orbit.x[2]))) if ok else math.nan,
                     "rotation_amp_deg_paper": paper.R3_KINEMATICS["rotation_amp_deg"],
                     "deviation_max_deg_ours": float(np.degrees(orbit.x[1].max())) if ok else math.nan,
                     "deviation_max_deg_paper": paper.R3_KINEMATICS["deviation_max_deg"],
                     "L_ours": orbit.L, "L_paper": float(r3.L), "max_floquet_modulus": orbit.max_floquet_modulus})
    return rows
