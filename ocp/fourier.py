"""Least-squares Fourier series of a periodic signal (Section IV, Table IV)."""
from __future__ import annotations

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
        Table IV's ``A sin(n w t + gamma)`` (Conventions.fourier_basis) or cosine.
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
