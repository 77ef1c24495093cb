"""Named prescribed kinematics (``--kinematics NAME``): motions from the paper and from measurements.

- ``table_iv:A1`` ... ``table_iv:B6``: a column of the paper's Table IV as first harmonics,
  ``phi = phi_0 + A_phi1 basis(2 pi t + gamma_phi)``, ``psi = psi_0 + A_psi1 basis(2 pi t +
  gamma_phi + delta_psi)`` and, in category B, ``theta = theta_0 + A_theta basis(4 pi t +
  gamma_phi + delta_theta)`` (the deviation's base harmonic is the second; its phase offset is
  read as ``Analysis.deviation_phase = "raw"``, the literal reading of the table, or
  ``"per_harmonic"``: ``2 gamma_phi + delta_theta``); in category A deviation is 0. The basis is
  ``Analysis.fourier_basis`` (cosine under the paper-implied reading). Time is the paper's: the
  input torque is ``tau_0 sin(2 pi t)``.
- ``muijres2014``: the measured fruit-fly stroke and pitch of Muijres et al. 2014 as Ke et al.
  2021 give them (``studies/data/ke2021/measured_kinematics.csv``), deviation 0, in the
  wingbeat time of 188.7 Hz, pitch in our sign (:func:`measured_fruit_fly`).
- any other NAME is a CSV file of periodic samples (``dynamics.prescribed.Prescription.from_csv``).
"""
from __future__ import annotations

import math
from pathlib import Path

from dynamics.prescribed import AngleSeries, Prescription
from ocp.analysis import Analysis
from studies import paper

TABLE_IV_PREFIX = "table_iv:"
NAMES = ("table_iv:A1..B6", "muijres2014", "FILE.csv")


def table_iv_cases() -> tuple:
    """The columns of Table IV: A1..A6, B1..B6."""
    return tuple(c for c in paper.table("table_iv_fourier").columns if c[0] in "AB" and c[1:].isdigit())


def table_iv_c_in(case: str) -> float:
    """The C_in of a Table IV case: 17, 19, ..., 27 for cases 1-6 (Section IV)."""
    return 15.0 + 2.0 * int(case[1:])


def table_iv(case: str, analysis: Analysis | None = None) -> Prescription:
    """Table IV's column ``case`` (e.g. "A3") as a prescription of all three angles (module docstring)."""
    analysis = analysis or Analysis()
    iv = paper.table("table_iv_fourier").set_index("row")
    if case not in table_iv_cases():
        raise ValueError(f"no Table IV case {case!r}; choose one of {', '.join(table_iv_cases())}")
    col = iv[case]

    def deg(row, default=0.0):
        v = col[row]
        return math.radians(float(v)) if v == v else math.radians(default)  # NaN: not in the table

    basis = analysis.fourier_basis
    g_phi = deg("gamma_phi_deg")
    phi = AngleSeries.harmonic(deg("phi_0_deg"), deg("A_phi1_deg"), g_phi, 1, basis)
    psi = AngleSeries.harmonic(deg("psi_0_deg"), deg("A_psi1_deg"), g_phi + deg("delta_psi_deg"), 1, basis)
    if case.startswith("B"):
        ref = g_phi if analysis.deviation_phase == "raw" else 2 * g_phi
        theta = AngleSeries.harmonic(deg("theta_0_deg"), deg("A_theta_deg"), ref + deg("delta_theta_deg"), 2, basis)
    else:
        theta = AngleSeries(0.0, (), ())
    return Prescription.fourier(source=f"Table IV of the paper, case {case}, first harmonics, {basis} basis",
                                phi=phi, theta=theta, psi=psi)


def resolve(name: str, analysis: Analysis | None = None) -> Prescription:
    """The prescription ``--kinematics NAME`` means (module docstring); ValueError naming the choices."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"--kinematics needs a name or a file ({', '.join(NAMES)})")
    if name.startswith(TABLE_IV_PREFIX):
        return table_iv(name[len(TABLE_IV_PREFIX):], analysis)
    if name == "muijres2014":
        from studies import validation_data

        return validation_data.measured_prescription()
    path = Path(name)
    if not path.is_file():
        raise ValueError(f"--kinematics {name!r} is neither a known motion ({', '.join(NAMES)}) nor a file")
    return Prescription.from_csv(path)
