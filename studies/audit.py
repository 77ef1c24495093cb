"""Power audit: can the drive deliver the power that the paper's lift and power loading imply?

This needs no model run, only the morphology (Table I) and the paper's own numbers. It is
the reason ``dynamics.Conventions.drive_reference`` defaults to ``"f_omega"``.

The bound
---------
The muscle torque is ``tau(t) = tau_0 sin(w t)`` with ``w = 2 pi f`` (MODEL.md, Muscles), and
the input power is ``P(t) = tau(t) dphi/dt``. Write any periodic stroke as a Fourier series,
``phi = phi_0 + sum_n A_n sin(n w t + gamma_n)``, so that
``dphi/dt = sum_n n w A_n cos(n w t + gamma_n)``. Over one cycle ``sin(w t)`` is orthogonal to
every ``cos(n w t + gamma_n)`` with ``n != 1``: only the first harmonic of the stroke
velocity correlates with the drive, and

    P_mean = tau_0 w A_1 <sin(w t) cos(w t + gamma_1)> = -tau_0 w A_1 sin(gamma_1) / 2
           = tau_0 w A_1 cos(lag) / 2  <=  tau_0 A_1 w / 2 = P_max,

with ``lag = -pi/2 - gamma_1`` the phase of the stroke velocity behind the torque. Equality
holds for ``phi = A_1 sin(w t - pi/2)`` (velocity in phase with the torque, resonance). With
``A_1`` the first-harmonic amplitude the bound is exact: no waveform, no aerodynamics and no
spring or inertia can make a drive of amplitude ``tau_0`` deliver more than ``P_max`` on a
stroke of first-harmonic amplitude ``A_1``.

Which amplitude is used: Table IV gives ``A_phi1``, the first harmonic, for the optima A1-A6
and B1-B6 (exact). Section III gives R3's "stroke amplitude" 72.2 deg without saying which
definition; it is used as a proxy read as half the peak-to-peak excursion. The proxy is exact
for a sinusoidal stroke; for any waveform ``A_1 <= (4 / pi)`` x the half peak-to-peak (a square
wave), so ``ratio_floor`` (the ratio times pi/4) is the smallest the ratio could be whatever the
waveform. R1, R2 and R4 have no published stroke amplitude: for them the audit gives the
first-harmonic amplitude the drive would need, ``Phi_needed = 2 P_paper / (tau_0 w)``, and
calls it impossible only when no stroke within half a turn each way could have it
(``A_1 <= (4 / pi) 180 deg = 229 deg``).

The paper's power
-----------------
``L = lift_wings * mean lift per wing / (m_body g)`` and ``PL = mean lift / mean input power``
(per wing; ``Analysis.power_loading = "ratio_of_means"``, the reading the package uses), so
each wing must draw ``P_paper = (L m_body g / lift_wings) / PL`` [W]. Table II gives L and PL of
R1-R4. Table IV gives no L or PL per case: Section IV says the lift constraint is active
(L = 1) and gives only the category means PL = 0.3306 s/m (A) and 0.3541 s/m (B); the per-case
PL of Figure 8(d) were not extracted. Those rows use L = 1 and the category mean, and say so
(column ``L_PL_source``).

The drive
---------
``tau_0 = C_in I_xx f^2 * drive_factor``: 1 under the literal reading (``f_squared``), 2 pi
under the paper-implied one (``f_omega``: ``tau_0 = C_in I_xx f w``). The two readings' ratios
P_paper / P_max therefore differ by exactly 2 pi. For R3 (C_in = 21, Phi = 72.2 deg, L = 1.56,
PL = 0.3141 s/m) the literal drive delivers at most 7.8e-6 W per wing where 4.9e-5 W are
needed (6.3 x the bound); the paper-implied drive's bound is 4.9e-5 W (ratio 1.0).

The phases (:func:`phase_audit`)
--------------------------------
Table IV also gives the stroke phase ``gamma_phi``, so for A1-B6 the mean input power is not
only bounded but known: ``-tau_0 w A_1 sin(gamma_phi) / 2`` if the phases belong to the sine
basis ``A sin(n w t + gamma)`` (``Analysis.fourier_basis = "sin"``, as printed) and
``-tau_0 w A_1 cos(gamma_phi) / 2`` for the cosine basis, both relative to the drive
``sin(w t)``. Only the combination that gives P_paper / P_delivered close to 1 in every case is
consistent with the paper's own power loading.
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from dynamics import Conventions
from dynamics.morphology import Morphology

READINGS = ("literal", "paper-implied")
"""The named readings of ``Conventions.reading`` the audit compares, literal first."""
AMPLITUDES = ("first_harmonic", "half_peak_to_peak", "not_given")
"""What a case's stroke amplitude is (see the module docstring)."""
MAX_FIRST_HARMONIC_DEG = 4 / math.pi * 180.0
"""Largest first-harmonic amplitude of a stroke within half a turn each way (a square wave) [deg]."""
BASES = ("sin", "cos")


@dataclass(frozen=True)
class AuditCase:
    """One case of the audit: the paper's numbers only.

    Attributes
    ----------
    name : str
    C_in : float
        Input torque coefficient [-].
    stroke_amp_deg : float
        Stroke amplitude [deg]; NaN when the paper gives none.
    L : float
        Lift-to-weight ratio, both wings [-].
    PL : float
        Power loading, mean lift / mean input power [s/m].
    amplitude : {"first_harmonic", "half_peak_to_peak", "not_given"}
        What ``stroke_amp_deg`` is.
    L_PL_source : str
        Where L and PL come from.
    gamma_phi_deg : float
        Stroke phase of Table IV [deg] (NaN for Table II).
    """

    name: str
    C_in: float
    stroke_amp_deg: float
    L: float
    PL: float
    amplitude: str = "half_peak_to_peak"
    L_PL_source: str = ""
    gamma_phi_deg: float = math.nan

    def __post_init__(self):
        if self.amplitude not in AMPLITUDES:
            raise ValueError(f"AuditCase.amplitude must be one of {AMPLITUDES}, got {self.amplitude!r}")
        for name in ("C_in", "L", "PL"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"AuditCase.{name} must be a positive finite number, got {v!r}")
        given = math.isfinite(self.stroke_amp_deg)
        if given == (self.amplitude == "not_given") or (given and self.stroke_amp_deg <= 0):
            raise ValueError(f"AuditCase {self.name}: stroke_amp_deg {self.stroke_amp_deg!r} does not fit "
                             f"amplitude {self.amplitude!r} (NaN exactly when 'not_given', else > 0)")


def as_case(case) -> AuditCase:
    """An :class:`AuditCase` from itself or a tuple ``(name, C_in, Phi_deg, L, PL[, amplitude, ...])``.

    A tuple's ``Phi_deg`` of None or NaN means "not given".
    """
    if isinstance(case, AuditCase):
        return case
    name, C_in, phi, L, PL, *rest = case
    phi = math.nan if phi is None else float(phi)
    if not rest:
        rest = ["not_given" if math.isnan(phi) else "half_peak_to_peak"]
    return AuditCase(str(name), float(C_in), phi, float(L), float(PL), *rest)


def _conventions(reading) -> Conventions:
    return reading if isinstance(reading, Conventions) else Conventions.reading(reading)


def drive_torque(C_in: float, reading="paper-implied", morphology: Morphology | None = None) -> float:
    """Drive amplitude ``tau_0 = C_in I_xx f^2 * drive_factor`` [N m].

    ``reading``: a name of ``Conventions.reading`` or a ``Conventions``. Fruit fly (Table I,
    I_xx = 6.77e-6 g mm^2, f = 240 Hz): I_xx f^2 = 3.90e-10 N m, so R3's C_in = 21 gives
    8.19e-9 N m literally and 5.15e-8 N m paper-implied.
    """
    morph = morphology or Morphology.fruit_fly()
    return float(C_in) * morph.torque_scale * _conventions(reading).drive_factor


def max_mean_power(tau_0: float, amplitude_rad: float, omega: float) -> float:
    """``P_max = tau_0 A_1 omega / 2`` [W]: the most a drive ``tau_0 sin(omega t)`` [N m] can put
    into a stroke of first-harmonic amplitude ``A_1`` [rad] at ``omega`` [rad/s], per cycle mean."""
    return 0.5 * tau_0 * amplitude_rad * omega


def harmonic_mean_power(tau_0: float, amplitude_rad: float, gamma_rad: float, omega: float,
                        basis: str = "sin") -> float:
    """Exact mean power [W] of ``tau_0 sin(omega t)`` on a stroke whose first harmonic is
    ``A sin(omega t + gamma)`` (``basis="sin"``) or ``A cos(omega t + gamma)`` (``"cos"``).

    ``<sin(w t) d/dt[A sin(w t + g)]> = -A w sin(g) / 2`` and
    ``<sin(w t) d/dt[A cos(w t + g)]> = -A w cos(g) / 2``; higher harmonics add nothing.
    """
    if basis not in BASES:
        raise ValueError(f"basis must be one of {BASES}, got {basis!r}")
    trig = math.sin if basis == "sin" else math.cos
    return -0.5 * tau_0 * amplitude_rad * omega * trig(gamma_rad)


def paper_power(L: float, PL: float, morphology: Morphology | None = None, lift_wings: int = 2) -> float:
    """Mean input power per wing the paper's L and PL imply, ``(L m_body g / lift_wings) / PL`` [W].

    R3 (L = 1.56, PL = 0.3141 s/m, 2 mg, two wings): 1.53e-5 N / 0.3141 s/m = 4.87e-5 W.
    """
    morph = morphology or Morphology.fruit_fly()
    return float(L) * morph.weight / lift_wings / float(PL)


def paper_cases() -> list[AuditCase]:
    """Table II's R1-R4 and Table IV's A1-A6, B1-B6 as audit cases.

    The paper's numbers are the package data of ``studies.paper`` (imported here, not at module
    import, so that ``ocp`` does not need ``studies``): Table II's C_in, L, PL; R3's stroke
    amplitude 72.2 deg (Section III; R1, R2, R4 have none); Table IV's ``A_phi1_deg`` and
    ``gamma_phi_deg`` at C_in = 17..27 (``studies.paper.TABLE_IV_C_IN``), with L = 1 and the
    category mean PL 0.3306 / 0.3541 s/m of Section IV.
    """
    from studies import paper

    cases = []
    for name, r in paper.table_ii().iterrows():
        phi = paper.R3_KINEMATICS["stroke_amp_deg"] if name == "R3" else math.nan
        cases.append(AuditCase(name, float(r["C_in"]), phi, float(r["L"]), float(r["PL"]),
                               "half_peak_to_peak" if name == "R3" else "not_given", "Table II"))
    iv = paper.table("table_iv_fourier").set_index("row")
    for cat in ("A", "B"):
        for C_in in paper.TABLE_IV_C_IN:
            name = paper.case_name(cat, C_in)
            cases.append(AuditCase(name, float(C_in), float(iv.loc["A_phi1_deg", name]), 1.0, paper.MEAN_PL[cat],
                                   "first_harmonic",
                                   f"L = 1 (active, Section IV); PL = category {cat} mean (Section IV; "
                                   "per-case PL only in Figure 8d)",
                                   float(iv.loc["gamma_phi_deg", name])))
    return cases


def _suffix(reading) -> str:
    return _conventions(reading).reading_name().replace("-", "_") if not isinstance(reading, str) \
        else reading.replace("-", "_")


def power_audit(cases: Iterable | None = None, morphology: Morphology | None = None, lift_wings: int = 2,
                readings: Sequence = READINGS) -> list[dict]:
    """The energy bound of every case under every reading (no model output is used).

    Parameters
    ----------
    cases : iterable of AuditCase or tuples ``(name, C_in, Phi_deg, L, PL)``, optional
        Default :func:`paper_cases` (R1-R4, A1-A6, B1-B6).
    morphology : Morphology, optional
        Default ``Morphology.fruit_fly()`` (Table I: 2 mg, 240 Hz, I_xx = 6.77e-6 g mm^2).
    lift_wings : int
        Wings sharing the lift (``Analysis.lift_wings``, 2).
    readings : sequence of reading names or Conventions
        Default ``("literal", "paper-implied")``.

    Returns
    -------
    list of dict
        One row per case: ``case, C_in, Phi_deg, amplitude, L, PL, L_PL_source, P_paper_W`` and,
        per reading with suffix ``_literal`` / ``_paper_implied``: ``tau0_Nm``, ``P_max_W`` (NaN
        when the paper gives no amplitude), ``ratio = P_paper / P_max``, ``ratio_floor`` (the
        ratio for the most favourable waveform of that half peak-to-peak), ``Phi_needed_deg``
        (first-harmonic amplitude the drive needs at the least) and ``verdict``: "possible"
        when ratio <= 1, else "impossible: needs x.x times the bound".
    """
    morph = morphology or Morphology.fruit_fly()
    omega = 2 * math.pi * morph.f
    rows = []
    for c in map(as_case, paper_cases() if cases is None else cases):
        P = paper_power(c.L, c.PL, morph, lift_wings)
        row = dict(case=c.name, C_in=c.C_in, Phi_deg=c.stroke_amp_deg, amplitude=c.amplitude, L=c.L, PL=c.PL,
                   L_PL_source=c.L_PL_source, P_paper_W=P)
        for reading in readings:
            s = _suffix(reading)
            tau_0 = drive_torque(c.C_in, reading, morph)
            needed = math.degrees(2 * P / (tau_0 * omega))
            if c.amplitude == "not_given":
                P_max = ratio = floor = math.nan
                if needed > MAX_FIRST_HARMONIC_DEG:
                    verdict = f"impossible: needs a stroke amplitude of {needed:.0f} deg"
                else:
                    verdict = f"undecided: possible only if the stroke amplitude is >= {needed:.1f} deg"
            else:
                P_max = max_mean_power(tau_0, math.radians(c.stroke_amp_deg), omega)
                ratio = P / P_max
                # a half peak-to-peak amplitude may hide a first harmonic up to 4/pi larger
                floor = ratio if c.amplitude == "first_harmonic" else ratio * math.pi / 4
                verdict = "possible" if ratio <= 1 else f"impossible: needs {ratio:.1f} times the bound"
            row.update({f"tau0_Nm_{s}": tau_0, f"P_max_W_{s}": P_max, f"ratio_{s}": ratio,
                        f"ratio_floor_{s}": floor, f"Phi_needed_deg_{s}": needed, f"verdict_{s}": verdict})
        rows.append(row)
    return rows


def phase_audit(cases: Iterable | None = None, morphology: Morphology | None = None, lift_wings: int = 2,
                readings: Sequence = READINGS, bases: Sequence[str] = BASES) -> list[dict]:
    """The mean input power the drive delivers on Table IV's first harmonic (A_phi1, gamma_phi).

    Only cases with a first-harmonic amplitude and a phase are used (A1-A6, B1-B6 by default).
    Per reading and basis (suffix e.g. ``_paper_implied_cos``): ``P_delivered_W`` from
    :func:`harmonic_mean_power` and ``ratio = P_paper / P_delivered`` (1 is consistent with the
    paper's PL; negative: the drive would absorb power).
    """
    morph = morphology or Morphology.fruit_fly()
    omega = 2 * math.pi * morph.f
    rows = []
    for c in map(as_case, paper_cases() if cases is None else cases):
        if c.amplitude != "first_harmonic" or not math.isfinite(c.gamma_phi_deg):
            continue
        P = paper_power(c.L, c.PL, morph, lift_wings)
        row = dict(case=c.name, C_in=c.C_in, A_phi1_deg=c.stroke_amp_deg, gamma_phi_deg=c.gamma_phi_deg,
                   P_paper_W=P)
        for reading in readings:
            tau_0 = drive_torque(c.C_in, reading, morph)
            for basis in bases:
                Pd = harmonic_mean_power(tau_0, math.radians(c.stroke_amp_deg), math.radians(c.gamma_phi_deg),
                                         omega, basis)
                s = f"{_suffix(reading)}_{basis}"
                row.update({f"P_delivered_W_{s}": Pd, f"ratio_{s}": P / Pd})
        rows.append(row)
    return rows


def audit_frame(*args, **kwargs) -> pd.DataFrame:
    """:func:`power_audit` as a DataFrame (same arguments)."""
    return pd.DataFrame(power_audit(*args, **kwargs))


def phase_frame(*args, **kwargs) -> pd.DataFrame:
    """:func:`phase_audit` as a DataFrame (same arguments)."""
    return pd.DataFrame(phase_audit(*args, **kwargs))


def format_cell(v, digits: int = 4) -> str:
    """One markdown table cell: numbers to ``digits`` significant digits, NaN and None empty,
    booleans as True/False, text with ``|`` made ``/``."""
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (int, float, np.integer, np.floating)):
        v = float(v)
        return "" if not math.isfinite(v) else f"{v:.{digits}g}"
    return str(v).replace("|", "/")


def markdown_table(df: pd.DataFrame, columns: Sequence[str] | None = None, digits: int = 4) -> str:
    """A pipe table of some columns (empty cells for NaN)."""
    cols = list(columns or df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(format_cell(r[c], digits) for c in cols) + " |" for _, r in df.iterrows()]
    return "\n".join(lines)


AUDIT_MD_COLUMNS = ("case", "C_in", "Phi_deg", "amplitude", "L", "PL", "P_paper_W",
                    "P_max_W_literal", "ratio_literal", "verdict_literal",
                    "P_max_W_paper_implied", "ratio_paper_implied", "verdict_paper_implied")
PHASE_MD_COLUMNS = ("case", "C_in", "A_phi1_deg", "gamma_phi_deg", "P_paper_W",
                    "ratio_literal_sin", "ratio_literal_cos", "ratio_paper_implied_sin", "ratio_paper_implied_cos")


def audit_markdown(cases: Iterable | None = None, morphology: Morphology | None = None, lift_wings: int = 2,
                   digits: int = 4) -> str:
    """The audit (both readings) and, where Table IV gives phases, the phase check, as markdown."""
    cases = paper_cases() if cases is None else [as_case(c) for c in cases]
    df = audit_frame(cases, morphology, lift_wings)
    out = [markdown_table(df, AUDIT_MD_COLUMNS, digits)]
    groups = df.groupby("L_PL_source", sort=False)["case"].apply(list)
    out += ["", "L and PL: " + "; ".join(f"{', '.join(names)}: {src or 'as given'}" for src, names in groups.items())
            + "."]
    ph = phase_frame(cases, morphology, lift_wings)
    if len(ph):
        out += ["", "Mean input power delivered on Table IV's first harmonic (A_phi1, gamma_phi), ratio = "
                "P_paper / P_delivered per reading and Fourier basis of the phases:", "",
                markdown_table(ph, PHASE_MD_COLUMNS, digits)]
    return "\n".join(out)
