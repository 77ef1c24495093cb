"""The external evidence the validation study compares with, shipped as package data.

``studies/data/ke2021/`` holds the numbers of Ke, Zhang, Shi & Chen 2021 (Aerospace Science and
Technology 110:106474; MATLAB code in the public repository xijunke/phase_shift) and of the
measured fruit-fly wingbeat they use (the Fourier fit of Muijres, Elzinga, Melis & Dickinson
2014, Science 344:172-177, 188.7 Hz). Each CSV names, in its ``#`` header, the file and variable
of every number. This module reads them; it computes nothing of its own beyond unit changes.

Time: the peer's series are in seconds with ``w = 1185.6 rad/s``; here they are in wingbeats,
``t_hat = w t / (2 pi)`` (period exactly 1; the peer's w is 2 pi 188.694 Hz, 3e-5 below
2 pi 188.7). Sign: the measured pitch ``psi_exp`` is our rotation ``psi`` as it stands: with that
sign the wing meets the air leading edge first in mid-stroke (angle of attack below 90 deg in
both half strokes, ``tests/studies/test_validation_data.py``), as a fly's wing does; with the
other it would be trailing edge first. The peer's own ODE state is ``-psi_exp`` (it plots
``-x(:,1)`` against ``psi_exp``), and in our frame that state is ``psi``: the peer's simulated
wing, whose pitch axis its code places off the chord, flies trailing edge first, and only the
magnitude of its pitch is compared with the measurement. The stroke has the same sign in both.

The measured deviation of the same wingbeat, which Ke et al. do not use, is ``measured_deviation.csv``:
the free-flight fits in the public repository FlyRanch/flycity (its header names file, commit and
variables). Its stroke and rotation are the ones above (the stroke's constant rounded to 3.9), so
its deviation belongs to the same series; its sign (tip above the stroke plane) is ours.
"""
from __future__ import annotations

import csv
import math
from importlib import resources

import numpy as np

from dynamics.prescribed import AngleSeries, Prescription

FOLDER = "ke2021"
CITATION = ("Ke, Zhang, Shi & Chen 2021, Aerospace Science and Technology 110:106474 (code: xijunke/phase_shift); "
            "measured kinematics: Muijres, Elzinga, Melis & Dickinson 2014, Science 344:172-177")
PITCH_SIGN = 1.0
"""Our rotation psi = PITCH_SIGN * the measured psi_exp (module docstring)."""
DEVIATION_SIGN = 1.0
"""Our deviation theta = DEVIATION_SIGN * the source's theta (``measured_deviation.csv``'s header)."""
DEVIATION_FILE = "measured_deviation.csv"
DEVIATION_SOURCE = ("FlyRanch/flycity @ 4a942857f6756ee86ec9d36a2b01ff755227d36a, "
                    "flytracker_tethered/muscle_analysis/workbook_20140412.ipynb: p_dev_free")


def _rows(name: str) -> list[dict]:
    path = resources.files("studies") / "data" / FOLDER / name
    text = path.read_text(encoding="utf-8")
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    return list(csv.DictReader(lines))


def parameters() -> dict:
    """``name -> (value, unit)`` of ``parameters.csv`` (the peer's numbers and our recomputations of its integrals)."""
    return {r["name"]: (float(r["value"]), r["unit"]) for r in _rows("parameters.csv")}


def value(name: str) -> float:
    return parameters()[name][0]


def _series(name: str, signs: dict) -> dict:
    """``angle -> AngleSeries`` [rad, wingbeats] of a file of rows ``angle, harmonic, cos_deg, sin_deg``,
    each angle times its sign in ``signs`` (1 where absent)."""
    coef: dict = {}
    for r in _rows(name):
        coef.setdefault(r["angle"], {})[int(r["harmonic"])] = (float(r["cos_deg"]), float(r["sin_deg"]))
    out = {}
    for angle, by_n in coef.items():
        n_max = max(by_n)
        sign = signs.get(angle, 1.0)
        c = [math.radians(sign * by_n.get(n, (0.0, 0.0))[0]) for n in range(1, n_max + 1)]
        s = [math.radians(sign * by_n.get(n, (0.0, 0.0))[1]) for n in range(1, n_max + 1)]
        out[angle] = AngleSeries(math.radians(sign * by_n[0][0]), tuple(c), tuple(s))
    return out


def measured_series() -> dict:
    """``angle -> AngleSeries`` [rad, wingbeats] of the measured stroke and pitch, in our sign."""
    return _series("measured_kinematics.csv", {"psi": PITCH_SIGN})


def deviation_source_series() -> dict:
    """``angle -> AngleSeries`` [rad, wingbeats] of ``measured_deviation.csv`` as its source gives them
    (``phi``, ``psi``, ``theta``; our signs, which are the source's): the stroke and rotation only to
    check that it is :func:`measured_series`'s wingbeat."""
    return _series(DEVIATION_FILE, {"theta": DEVIATION_SIGN})


def measured_deviation() -> AngleSeries:
    """The measured deviation theta [rad, wingbeats] of the same wingbeat (8 harmonics), in our sign."""
    return deviation_source_series()["theta"]


def measured_prescription(free_pitch: bool = False, deviation: bool = False) -> Prescription:
    """The measured stroke (and, unless ``free_pitch``, the measured pitch); the deviation held at 0,
    or with ``deviation`` the measured one (:func:`measured_deviation`)."""
    m = measured_series()
    theta = measured_deviation() if deviation else AngleSeries(0.0, (), ())
    angles = {"phi": m["phi"], "theta": theta}
    if not free_pitch:
        angles["psi"] = m["psi"]
    what = f"measured deviation ({DEVIATION_SOURCE})" if deviation else "deviation 0"
    return Prescription.fourier(source=f"measured fruit fly (Muijres et al. 2014 as given by Ke et al. 2021), {what}",
                                **angles)


def fig6a() -> tuple[np.ndarray, np.ndarray]:
    """Their Fig. 6a: hinge stiffness [N m/rad] and peak simulated pitch [deg] (13 points)."""
    rows = _rows("fig6a_pitch_vs_hinge.csv")
    k = np.array([float(r["k_h_uN_um_per_rad"]) for r in rows]) * 1e-12
    return k, np.array([float(r["psi_peak_deg"]) for r in rows])


def hinge_stiffness() -> float:
    """The hinge stiffness of their reference run [N m/rad] (2281 uN um/rad as their ODE uses it)."""
    k, unit = parameters()["k_h"]
    assert unit == "uN um/rad"
    return k * 1e-12


def reported_peak_pitch() -> float:
    """Their reported peak pitch at :func:`hinge_stiffness` [deg] (70.67)."""
    return value("psi_max_reported")
