"""Reference implementation of the peer model's passive-pitch equation, as its code writes it.

The peer is Ke, Zhang, Shi & Chen (2021), "The numerical solution for flapping wing hovering
wingbeat dynamics", Aerospace Science and Technology 110:106474, whose MATLAB code is the
GitHub repository xijunke/phase_shift. Its file ``src/Euler_Motion_Eq6_fruitfly_4itemTorq2_1.m``
solves one degree of freedom, the pitch ``x(1)`` of a fruit-fly wing about its span axis, while
the stroke ``phi(t)`` is prescribed by the measured series of Muijres et al. (2014). This module
re-derives that ODE in numpy (our own code and wording, nothing copied) and integrates it with a
fixed-step RK4, so that our model can be validated against theirs term by term.

Every number comes from ``studies/data/ke2021/*.csv`` (see the ``#`` comments there for the file
and variable each one is taken from); this file holds only the equations and unit conversions.

Units are the peer's: mg, mm, s, rad, so moments are in mg mm^2 s^-2 = 1e-12 N m = uN um, and
the hinge stiffness ``k_h`` is in uN um/rad.

The peer's wing frame (from the comments and the kinematics in ``passive_rot``): x along the
span, the pitch axis, from root to tip; y normal to the wing; z along the chord, positive towards
the leading edge (the side the centre-of-pressure offset ``Y_cp > 0`` points to). Its angular
velocity is ``(dpsi, dphi sin psi, dphi cos psi)``, so at ``psi = 0`` the chord is parallel to the
stroke axis (the wing is vertical) and a span station r moves with ``(v_y, v_z) = r dphi (cos psi,
-sin psi)``.

What the code does that a reader might not expect (kept here as written; see parameters.csv):
the leading-edge polynomial, fitted in the span coordinate x [mm], is evaluated at r_nd in
[0, 1], which puts the centre of pressure ahead of the pitch axis (``Y_cp(90 deg) = +0.39`` mean
chords), so the solution flies with ``|alpha| > 90 deg`` (by its own ``alpha_cal``) over 97 % of
the cycle; the added-mass coefficients come from ``wing_shape_fruitfly_nine`` (no axis shift);
the rotational-circulation moment carries ``C_R/2``.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from importlib import resources

import numpy as np
from numpy.polynomial import polynomial as P

FILES = ("measured_kinematics.csv", "fig6a_pitch_vs_hinge.csv", "parameters.csv", "planform.csv")
"""The package-data tables of the peer model, in studies/data/ke2021/."""


def data_dir():
    """The folder of the peer's tables (an importlib Traversable)."""
    return resources.files("studies") / "data" / "ke2021"


def read_table(name: str) -> tuple[list[str], list[dict[str, str]]]:
    """The leading ``#`` comment lines and the rows (header -> text) of one table of :data:`FILES`."""
    lines = (data_dir() / name).read_text(encoding="utf-8").splitlines()
    comments = [ln for ln in lines if ln.startswith("#")]
    body = [ln for ln in lines if ln.strip() and not ln.startswith("#")]
    return comments, list(csv.DictReader(body))


def parameters() -> dict[str, float]:
    """``parameters.csv`` as name -> value (units in its ``unit`` column)."""
    return {row["name"]: float(row["value"]) for row in read_table("parameters.csv")[1]}


def fourier_coefficients(angle: str) -> tuple[np.ndarray, np.ndarray]:
    """Cosine and sine coefficients [deg] of the measured ``"phi"`` or ``"psi"``, indexed by harmonic (0 = constant)."""
    rows = [r for r in read_table("measured_kinematics.csv")[1] if r["angle"] == angle]
    if not rows:
        raise ValueError(f"no measured series {angle!r}; known: phi, psi")
    n = max(int(r["harmonic"]) for r in rows) + 1
    a, b = np.zeros(n), np.zeros(n)
    for r in rows:
        a[int(r["harmonic"])] = float(r["cos_deg"])
        b[int(r["harmonic"])] = float(r["sin_deg"])
    return a, b


def measured_series(t, angle: str, order: int = 0, omega: float | None = None) -> np.ndarray:
    """The measured Fourier series or its ``order``-th time derivative, in rad/s^order.

    Parameters
    ----------
    t : array_like
        The peer's time [s].
    angle : {"phi", "psi"}
        Stroke (``stroke_exp``'s phi) or measured pitch (``psi_exp``; the peer's ODE state is its negative).
    order : int
        0, 1 or 2 (exact derivatives of the series, as ``stroke_exp`` writes dphi and ddphi).
    omega : float, optional
        Angular frequency [rad/s]; default ``parameters()["omega"]`` (the peer's w).
    """
    w = parameters()["omega"] if omega is None else omega
    a, b = fourier_coefficients(angle)
    t = np.asarray(t, dtype=float)
    n = np.arange(len(a))
    arg = np.multiply.outer(t, n * w)
    # d^k/dt^k of cos(n w t) and sin(n w t): rotate the phase by k quarter turns, scale by (n w)^k
    k = order
    y = (np.cos(arg + k * math.pi / 2) @ (a * (n * w) ** k) + np.sin(arg + k * math.pi / 2) @ (b * (n * w) ** k))
    return np.radians(y)


def stroke(t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """phi [rad], dphi [rad/s], ddphi [rad/s^2] at the peer's times t [s] (their ``stroke_exp``)."""
    return tuple(measured_series(t, "phi", k) for k in range(3))


def centre_of_pressure(alpha, p: dict | None = None):
    """Chordwise centre of pressure [mean chords, + towards the leading edge] of ``COP_Ycpnd2_fruitfly3``.

    Its integral reduces to ``Y0 - Y1 (cop_slope |alpha| / pi + cop_offset)``, alpha in rad.
    """
    p = parameters() if p is None else p
    return p["Y0"] - p["Y1"] * (p["cop_slope"] * np.abs(alpha) / math.pi + p["cop_offset"])


def force_coefficients(alpha, p: dict | None = None):
    """(C_L, C_D, C_N) of ``passive_rot`` at alpha [rad]; C_L and C_D carry sign(alpha)."""
    p = parameters() if p is None else p
    a = np.abs(alpha)
    s = np.sign(alpha)
    a_deg = np.degrees(a)
    c_l = s * (p["CL_a"] + p["CL_b"] * np.sin(np.radians(p["CL_c"] * a_deg - p["CL_d"])))
    c_d = s * (p["CD_a"] - p["CD_b"] * np.cos(np.radians(p["CD_c"] * a_deg - p["CD_d"])))
    return c_l, c_d, np.cos(a) * c_l + np.sin(a) * c_d


def angle_of_attack(psi, dphi):
    """The ODE's alpha [rad] (``alpha_cal``): atan2(v_y, v_z), v_y = dphi cos psi, v_z = -dphi sin psi.

    For dphi > 0 this is ``pi/2 + psi``, for dphi < 0 ``psi - pi/2``. (The post-processing of the
    peer's main function uses atan2(v_y, -v_z) instead, the opposite sign of psi.)
    """
    return np.arctan2(dphi * np.cos(psi), -dphi * np.sin(psi))


def hinge_stiffness(p: dict | None = None) -> float:
    """k_h [uN um/rad as the ODE uses it] = k_hinge E t^3 W / (12 L) * 1e9, hinge constants in SI.

    The peer's factor 1e9 converts N m to uN mm, not to the uN um of the ODE's moments; the
    number is used as uN um/rad all the same (see parameters.csv, row k_h).
    """
    p = parameters() if p is None else p
    return p["k_hinge"] * p["E_h"] * p["t_h"] ** 3 * p["W_h"] / (12 * p["L_h1"]) * 1e9


def inertia_denominator(p: dict | None = None) -> float:
    """I_den = I_xx + k_am I_xxam - k_inert z_com^2 m_wing [mg mm^2]."""
    p = parameters() if p is None else p
    return p["I_xx"] + p["k_am"] * p["I_xxam"] - p["k_inert"] * p["z_com"] ** 2 * p["m_wing"]


def fig6a_stiffnesses(p: dict | None = None) -> np.ndarray:
    """The 13 k_h [uN um/rad] of Fig. 6a: (2 pi lambda f)^2 I_den, lambda = linspace(first, last, n)."""
    p = parameters() if p is None else p
    lam = np.linspace(p["fig6a_lambda_first"], p["fig6a_lambda_last"], int(p["fig6a_n"]))
    return (2 * math.pi * lam * p["f"]) ** 2 * inertia_denominator(p)


def pitch_moments(t, psi, dpsi, p: dict | None = None, k_h: float | None = None) -> dict:
    """The terms of ``passive_rot`` at state (psi [rad], dpsi [rad/s]) and time t [s] (arrays broadcast).

    Returns a dict of the four aerodynamic moments ``M_xtrans, M_xrd, M_xam, M_xrotcirc``, the
    switched-off ``M_inert_x``, ``M_hinge`` [mg mm^2/s^2] and ``ddpsi`` [rad/s^2].
    """
    p = parameters() if p is None else p
    k_h = hinge_stiffness(p) if k_h is None else k_h
    _, dphi, ddphi = stroke(t)
    psi = np.asarray(psi, dtype=float)
    dpsi = np.asarray(dpsi, dtype=float)
    # angular velocity and acceleration in the wing frame (x span, y normal, z chord)
    w_x = dpsi
    w_y = dphi * np.sin(psi)
    w_z = dphi * np.cos(psi)
    dw_z = ddphi * np.cos(psi) - dphi * dpsi * np.sin(psi)
    alpha = angle_of_attack(psi, dphi)
    speed = np.hypot(w_z, w_y)                 # |dphi|: velocity per unit span
    _, _, c_n = force_coefficients(alpha, p)
    y_cp = centre_of_pressure(alpha, p)
    out = {
        "M_xtrans": np.sign(alpha) * np.abs(c_n) * speed ** 2 * y_cp * p["k_xaero"] * p["M_xaercoeff"],
        "M_xrd": -w_x * np.abs(w_x) * p["C_RD"] * p["M_xrdcoeff"],
        "M_xam": p["k_am"] * (-p["I_xzam"] * (dw_z + w_x * w_y)),
        "M_xrotcirc": -w_x * speed * y_cp * p["k_xRot"] * p["C_R"] * p["M_xRotcoeff"],
        "M_inert_x": -p["k_inert"] * p["z_com"] * p["m_wing"] * (ddphi * np.cos(psi) * p["x_com"]
                                                                   + dphi ** 2 * np.sin(2 * psi) / 2 * p["z_com"]),
        "M_hinge": -k_h * psi,
    }
    m_x = sum(out.values())
    out["ddpsi"] = (m_x - p["I_xz"] * ddphi * np.cos(psi) + 0.5 * p["I_xx"] * dphi ** 2 * np.sin(2 * psi)) \
        / inertia_denominator(p)
    return out


@dataclass(frozen=True)
class PeerPitch:
    """A run of the peer's pitch ODE.

    Attributes
    ----------
    t : ndarray
        The peer's time [s], from ``t_start`` over ``n`` periods T = 1/f.
    psi, dpsi : ndarray
        The ODE state x(1) [rad] and x(2) [rad/s]; the measured pitch is ``-psi`` in their comparison.
    psi_max_deg : float
        max(x(:,1)) [deg], the peer's ``psi_max`` (over the whole run, transient included).
    k_h : float
        Hinge stiffness used [uN um/rad].
    """

    t: np.ndarray
    psi: np.ndarray
    dpsi: np.ndarray
    psi_max_deg: float
    k_h: float


def peer_pitch(k_h_uN_um: float | None = None, t_end_periods: float | None = None,
               steps_per_period: int = 4000) -> PeerPitch:
    """Integrate the peer's ``fun_psi`` (function ``passive_rot``) with a fixed-step RK4.

    Parameters
    ----------
    k_h_uN_um : float, optional
        Hinge stiffness [uN um/rad]; default the peer's, ``parameters()["k_h"]`` = 2281.1.
    t_end_periods : float, optional
        Length of the run in periods T = 1/f; default the peer's ``n_periods`` (5).
    steps_per_period : int
        RK4 steps per period T.

    Returns
    -------
    PeerPitch
        From the peer's initial state ``(psi_init, dpsi_init)`` at ``t_start``.
    """
    p = parameters()
    k_h = p["k_h"] if k_h_uN_um is None else float(k_h_uN_um)
    periods = p["n_periods"] if t_end_periods is None else float(t_end_periods)
    n_steps = int(round(periods * steps_per_period))
    t0 = p["t_start"]
    h = periods / p["f"] / n_steps
    t = t0 + h * np.arange(n_steps + 1)
    # the stroke at every step and half step, evaluated once
    _, dphi_all, ddphi_all = stroke(t0 + 0.5 * h * np.arange(2 * n_steps + 1))
    dphi_all, ddphi_all = dphi_all.tolist(), ddphi_all.tolist()

    # the same terms as pitch_moments, on scalars (math is much faster than numpy here)
    sin, cos, atan2, fabs = math.sin, math.cos, math.atan2, math.fabs
    deg, rad, pi = math.degrees, math.radians, math.pi
    c_trans = p["k_xaero"] * p["M_xaercoeff"]
    c_rd = p["C_RD"] * p["M_xrdcoeff"]
    c_am = p["k_am"] * p["I_xzam"]
    c_rot = p["k_xRot"] * p["C_R"] * p["M_xRotcoeff"]
    c_in = p["k_inert"] * p["z_com"] * p["m_wing"]
    x_com, z_com = p["x_com"], p["z_com"]
    i_xz, i_xx, i_den = p["I_xz"], p["I_xx"], inertia_denominator(p)
    y0, y1, cs, co = p["Y0"], p["Y1"], p["cop_slope"], p["cop_offset"]
    la, lb, lc, ld = p["CL_a"], p["CL_b"], p["CL_c"], p["CL_d"]
    da, db, dc, dd = p["CD_a"], p["CD_b"], p["CD_c"], p["CD_d"]

    def rhs(j, psi, dpsi):
        dphi, ddphi = dphi_all[j], ddphi_all[j]
        s_psi, c_psi = sin(psi), cos(psi)
        w_y, w_z = dphi * s_psi, dphi * c_psi
        alpha = atan2(w_z, -w_y)
        a = fabs(alpha)
        sg = (alpha > 0) - (alpha < 0)
        c_l = sg * (la + lb * sin(rad(lc * deg(a) - ld)))
        c_d = sg * (da - db * cos(rad(dc * deg(a) - dd)))
        c_n = cos(a) * c_l + sin(a) * c_d
        speed2 = w_z * w_z + w_y * w_y
        y_cp = y0 - y1 * (cs * a / pi + co)
        m_x = (sg * fabs(c_n) * speed2 * y_cp * c_trans
               - dpsi * fabs(dpsi) * c_rd
               - c_am * ((ddphi * c_psi - dphi * dpsi * s_psi) + dpsi * w_y)
               - dpsi * math.sqrt(speed2) * y_cp * c_rot
               - c_in * (ddphi * c_psi * x_com + dphi * dphi * sin(2 * psi) / 2 * z_com)
               - k_h * psi)
        return dpsi, (m_x - i_xz * ddphi * c_psi + 0.5 * i_xx * dphi * dphi * sin(2 * psi)) / i_den

    psi = np.empty(n_steps + 1)
    dpsi = np.empty(n_steps + 1)
    x1, x2 = p["psi_init"], p["dpsi_init"]
    psi[0], dpsi[0] = x1, x2
    for i in range(n_steps):
        j = 2 * i
        k1 = rhs(j, x1, x2)
        k2 = rhs(j + 1, x1 + 0.5 * h * k1[0], x2 + 0.5 * h * k1[1])
        k3 = rhs(j + 1, x1 + 0.5 * h * k2[0], x2 + 0.5 * h * k2[1])
        k4 = rhs(j + 2, x1 + h * k3[0], x2 + h * k3[1])
        x1 += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        x2 += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        psi[i + 1], dpsi[i + 1] = x1, x2
    return PeerPitch(t, psi, dpsi, float(np.degrees(psi.max())), k_h)


def lumped_coefficients(p: dict | None = None, leading_edge: str = "code") -> dict[str, float]:
    """The peer's lumped planform coefficients, recomputed from the polynomials in parameters.csv.

    Parameters
    ----------
    leading_edge : {"code", "physical"}
        ``"code"``: the leading-edge polynomial evaluated at r_nd in [0, 1], as their code does;
        ``"physical"``: evaluated at x = xr + r_nd R [mm] and measured from the root-tip axis
        (minus x_mod_Root), the physically consistent choice.

    Returns
    -------
    dict
        F_ndTrans, M_xaercoeff, Z_rnd, M_xrdcoeff, F_ndRot, M_xRotcoeff, I_xzam, I_xxam (of
        ``wing_shape_fruitfly_nine``, no axis shift), Y0, Y1 (6-digit chord polynomial) and, for
        ``"code"`` only, I_xzam_sixteen, I_xxam_sixteen (sixteen_1's shift x_mod_Root applied to the
        r_nd-evaluated edge) [mg, mm].
    """
    p = parameters() if p is None else p
    R, cbar, xr = p["R_wingeff"], p["C_avereff"], p["xr"]
    rho = p["rho"] * 1e-3                      # kg/m^3 -> mg/mm^3
    chord = np.array([p[f"chord_poly_c{k}"] for k in range(7)])
    chord6 = np.array([p[f"chord_poly6_c{k}"] for k in range(7)])
    le_mm = np.array([p[f"le_poly_c{k}"] for k in range(7)])
    shift = p["x_mod_Root"] / cbar
    if leading_edge == "code":
        le = le_mm / cbar
    elif leading_edge == "physical":
        at_x = np.zeros(1)                     # the polynomial in x composed with x = xr + R r_nd
        for k, c in enumerate(le_mm):
            at_x = P.polyadd(at_x, c * P.polypow([xr, R], k))
        le = P.polysub(at_x / cbar, [shift])
    else:
        raise ValueError(f"leading_edge must be 'code' or 'physical', got {leading_edge!r}")

    def integral(poly):
        return float(P.polyval(1.0, P.polyint(poly)) - P.polyval(0.0, P.polyint(poly)))

    rx = np.array([xr / R, 1.0])               # r_nd + xr_nd

    def added_mass(c, lever):
        i3 = integral(P.polymul(P.polymul(rx, P.polypow(c, 2)), lever))
        i4 = integral(P.polymul(P.polypow(c, 2), P.polyadd(P.polypow(lever, 2), P.polypow(c, 2) / 32)))
        return math.pi * rho * cbar ** 3 * R ** 2 * i3 / 4, math.pi * rho * cbar ** 4 * R * i4 / 4

    f_tr = integral(P.polymul(P.polypow(rx, 2), chord))
    z_rnd = integral(P.polyadd(P.polypow(le, 4), P.polypow(P.polysub(le, chord), 4)) / 4)
    f_rot = integral(P.polymul(rx, P.polypow(chord, 2)))
    i_xzam, i_xxam = added_mass(chord, P.polysub(chord / 2, le))
    i_xzam16, i_xxam16 = added_mass(chord, P.polysub(chord / 2, P.polysub(le, [shift])))
    f6 = integral(P.polymul(P.polypow(rx, 2), chord6))
    out = {
        "F_ndTrans": f_tr, "M_xaercoeff": 0.5 * rho * cbar ** 2 * R ** 3 * f_tr,
        "Z_rnd": z_rnd, "M_xrdcoeff": 0.5 * rho * cbar ** 4 * R * z_rnd,
        "F_ndRot": f_rot, "M_xRotcoeff": 0.5 * rho * cbar ** 3 * R ** 2 * f_rot,
        "I_xzam": i_xzam, "I_xxam": i_xxam,
        "Y0": integral(P.polymul(le, P.polymul(P.polypow(rx, 2), chord6))) / f6,
        "Y1": integral(P.polymul(P.polypow(rx, 2), P.polypow(chord6, 2))) / f6,
    }
    if leading_edge == "code":             # sixteen_1's shifted lever only makes sense on the code's edge
        out.update(I_xzam_sixteen=i_xzam16, I_xxam_sixteen=i_xxam16)
    return out
