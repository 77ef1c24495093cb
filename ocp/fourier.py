"""Least-squares Fourier series of a periodic signal, and the Fourier analysis of a wingbeat (Section IV, Table IV)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FourierSeries:
    """``y = c0 + sum_n A_n basis(2 pi n t + gamma_n)``, t in wingbeats.

    Attributes
    ----------
    constant : float
        c0, units of the signal.
    amplitudes, phases : ndarray (n_harmonics,)
        A_n (>= 0) and gamma_n [rad, in (-pi, pi]] for n = 1..n_harmonics.
    basis : {"sin", "cos"}
    residual_rms : float
        RMS of the fit's residual.
    """

    constant: float
    amplitudes: np.ndarray
    phases: np.ndarray
    basis: str
    residual_rms: float

    @property
    def base_harmonic(self) -> int:
        """Harmonic number (1 = driving frequency) of the largest amplitude."""
        return int(np.argmax(self.amplitudes)) + 1

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        n = np.arange(1, len(self.amplitudes) + 1)
        arg = 2 * np.pi * np.outer(t, n) + self.phases
        f = np.sin if self.basis == "sin" else np.cos
        return self.constant + f(arg) @ self.amplitudes


def fit_fourier(t, y, n_harmonics: int = 5, basis: str = "sin") -> FourierSeries:
    """Fit a Fourier series with the drive's period (1 wingbeat) to samples ``y(t)``.

    Parameters
    ----------
    t : array (N,)
        Sample times [wingbeats]; should cover whole wingbeats, uniformly sampled.
    y : array (N,)
    n_harmonics : int
    basis : {"sin", "cos"}
        Table IV's ``A sin(n w t + gamma)`` (Analysis.fourier_basis) or cosine.
    """
    if basis not in ("sin", "cos"):
        raise ValueError(f"basis must be 'sin' or 'cos', got {basis!r}")
    if n_harmonics < 1:
        raise ValueError(f"n_harmonics must be >= 1, got {n_harmonics}")
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    n = np.arange(1, n_harmonics + 1)
    arg = 2 * np.pi * np.outer(t, n)
    A = np.hstack([np.ones((len(t), 1)), np.sin(arg), np.cos(arg)])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    a, b = coef[1:1 + n_harmonics], coef[1 + n_harmonics:]
    amp = np.hypot(a, b)
    # A sin(x + g) = A cos g sin x + A sin g cos x;  A cos(x + g) = A cos g cos x - A sin g sin x
    phase = np.arctan2(b, a) if basis == "sin" else np.arctan2(-a, b)
    resid = y - A @ coef
    return FourierSeries(float(coef[0]), amp, phase, basis, float(np.sqrt(np.mean(resid ** 2))))


ANGLE_ROWS = {"phi": 0, "theta": 1, "psi": 2}
"""Angle name -> state row."""
TABLE_IV_ROWS = ("phi_0_deg", "psi_0_deg", "theta_0_deg", "A_phi1_deg", "A_psi1_deg", "A_theta_deg",
                 "gamma_phi_deg", "delta_psi_deg", "delta_theta_deg")
"""Rows of the paper's Table IV (studies/data/table_iv_fourier.csv), in order."""
EXTRA_FOURIER_ROWS = ("phi_base_harmonic", "psi_base_harmonic", "theta_base_harmonic",
                      "gamma_psi_deg", "gamma_theta_deg", "fit_rms_deg")
"""Further rows of our Fourier analysis (base frequency of each angle in drive harmonics)."""


ABSENT_HARMONIC = 1e-9
"""A harmonic of at most this times the largest |angle| of the wingbeat is absent (a held angle, up
to a solver's rounding): ``fourier_table`` gives the phase rows that use it as NaN."""


def wrap_deg(a):
    """Angle(s) wrapped to (-180, 180] [deg]."""
    a = np.asarray(a, dtype=float)
    w = -((-a + 180.0) % 360.0 - 180.0)
    return float(w) if w.ndim == 0 else w


def fourier_table(t, x, basis: str = "sin", deviation_phase: str = "raw", n_harmonics: int = 5) -> dict:
    """Table IV column of one periodic wingbeat (Section IV's Fourier analysis).

    Parameters
    ----------
    t : array (N,)
        Uniform samples of exactly one wingbeat [wingbeats] (end point excluded).
    x : array (>=3, N)
        phi, theta, psi [rad] on ``t`` (rates ignored).
    basis : {"sin", "cos"}
        Analysis.fourier_basis.
    deviation_phase : {"raw", "per_harmonic"}
        Analysis.deviation_phase: gamma_theta of the deviation's base harmonic as fitted,
        or minus n times gamma_phi1 (n its harmonic number) instead of gamma_phi1.
    n_harmonics : int

    Returns
    -------
    dict
        TABLE_IV_ROWS and EXTRA_FOURIER_ROWS: constant terms, first-harmonic amplitudes,
        the deviation's base-harmonic amplitude [deg], gamma_phi1 and the offsets
        delta_psi = gamma_psi1 - gamma_phi1, delta_theta [deg, wrapped to (-180, 180]],
        and each angle's base harmonic (1 = driving frequency). An angle with no harmonic
        (:data:`ABSENT_HARMONIC`, e.g. held at 0) has NaN phase rows.
    """
    x = np.asarray(x, dtype=float)
    fits = {a: fit_fourier(t, np.degrees(x[i]), n_harmonics, basis) for a, i in ANGLE_ROWS.items()}
    phi, psi, theta = fits["phi"], fits["psi"], fits["theta"]
    scale = float(np.max(np.abs(np.degrees(x[:3]))))

    def phase(series, k):
        # a held angle has no phase: arctan2(0, 0) = 0 would give it one, offset by -gamma_phi1
        absent = series.amplitudes[k] <= ABSENT_HARMONIC * scale
        return math.nan if absent else math.degrees(series.phases[k])

    g_phi = phase(phi, 0)
    n_th = theta.base_harmonic
    g_th = phase(theta, n_th - 1)
    g_psi = phase(psi, 0)
    ref = g_phi if deviation_phase == "raw" else n_th * g_phi
    return {
        "phi_0_deg": phi.constant, "psi_0_deg": psi.constant, "theta_0_deg": theta.constant,
        "A_phi1_deg": float(phi.amplitudes[0]), "A_psi1_deg": float(psi.amplitudes[0]),
        "A_theta_deg": float(theta.amplitudes[n_th - 1]),
        "gamma_phi_deg": wrap_deg(g_phi), "delta_psi_deg": wrap_deg(g_psi - g_phi),
        "delta_theta_deg": wrap_deg(g_th - ref),
        "phi_base_harmonic": phi.base_harmonic, "psi_base_harmonic": psi.base_harmonic,
        "theta_base_harmonic": n_th, "gamma_psi_deg": wrap_deg(g_psi),
        "gamma_theta_deg": wrap_deg(g_th),
        "fit_rms_deg": max(phi.residual_rms, psi.residual_rms, theta.residual_rms),
    }
