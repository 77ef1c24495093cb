"""Wing morphology: planform, mass properties and the chord moments of the span integrals.

The planform is Ellington's beta-distributed chord (Ellington 1984): in r_hat = r/R the
chord is ``c(r_hat) = c_bar * Beta(r_hat; p, q)`` with ``p, q`` set by the first and second
radii of area moment. Every span integral of the quasi-steady model reduces to a moment
``int_0^R r^a c(r)^b dr`` (the angle of attack does not depend on span), which has the
closed form ``R^(a+1) c_bar^b B(a + b(p-1) + 1, b(q-1) + 1) / B(p, q)^b``.

Rigid-body properties (mass, inertia, centre of mass) are taken from Table I as given: they
are not those of the beta planform (Table I's centre of mass is a rectangle's). Both are
fields of :class:`Morphology`, so either can be replaced.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

G_ACCEL = 9.81
"""Gravitational acceleration [m/s^2]."""


def _log_beta(a: float, b: float) -> float:
    return math.lgamma(a) + math.lgamma(b) - math.lgamma(a + b)


@dataclass(frozen=True)
class Morphology:
    """Wing and body parameters (SI units throughout).

    Attributes
    ----------
    R : float
        Wing length [m].
    c_bar : float
        Mean chord [m].
    r1_hat, r2_hat : float
        Non-dimensional radii of the first and second moments of wing area [-].
    m_w : float
        Wing mass [kg].
    I_xx, I_yy, I_zz : float
        Moments of inertia about the wing axes x (normal), y (span), z (chord) [kg m^2].
    I_yz : float
        Magnitude of the product of inertia ``|int y z dm|`` [kg m^2]; its sign follows the
        side of the chord (:attr:`dynamics.conventions.Conventions.chord_side`).
    y_com, z_com : float
        Centre of mass along the span and along the chord from the leading edge [m]
        (``z_com`` is a distance, its side also follows ``chord_side``).
    m_body : float
        Insect body mass [kg].
    f : float
        Flapping (driving) frequency [Hz].
    rho_air : float
        Air density [kg/m^3].
    C_rd : float
        Rotational damping coefficient (Whitney & Wood 2010) [-].
    x0_hat : float
        Pitch-axis position as a fraction of the chord from the leading edge [-].
    source : str
        Where the numbers come from.
    """

    R: float
    c_bar: float
    r1_hat: float
    r2_hat: float
    m_w: float
    I_xx: float
    I_yy: float
    I_zz: float
    I_yz: float
    y_com: float
    z_com: float
    m_body: float
    f: float
    rho_air: float = 1.225
    C_rd: float = 5.0
    x0_hat: float = 0.0
    source: str = field(default="", compare=False)

    def __post_init__(self):
        for name in ("R", "c_bar", "m_w", "I_xx", "I_yy", "I_zz", "m_body", "f", "rho_air"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"Morphology.{name} must be a positive finite number, got {value!r}")
        if not 0 < self.r1_hat < self.r2_hat < 1:
            raise ValueError(
                f"Morphology needs 0 < r1_hat < r2_hat < 1, got r1_hat={self.r1_hat}, r2_hat={self.r2_hat}")
        if self.r2_hat ** 2 - self.r1_hat ** 2 >= self.r1_hat * (1 - self.r1_hat):
            raise ValueError("Morphology: r2_hat too large for a beta planform (p, q would be <= 0)")
        if self.I_yy * self.I_zz - self.I_yz ** 2 <= 0:
            raise ValueError("Morphology: inertia tensor is not positive definite (I_yy I_zz <= I_yz^2)")

    @classmethod
    def fruit_fly(cls) -> "Morphology":
        """Drosophila wing of Table I of the paper (000_ff3e69ed7fd9cf3c), body 2 mg, 240 Hz."""
        g_mm2 = 1e-3 * 1e-6  # g mm^2 -> kg m^2
        return cls(
            R=3e-3, c_bar=0.97e-3, r1_hat=0.45, r2_hat=0.5178,
            m_w=1.6e-9,
            I_xx=6.77e-6 * g_mm2, I_yy=9.53e-7 * g_mm2, I_zz=5.82e-6 * g_mm2, I_yz=1.64e-6 * g_mm2,
            y_com=1.5e-3, z_com=0.485e-3,
            m_body=2e-6, f=240.0, rho_air=1.225, C_rd=5.0, x0_hat=0.0,
            source="Table I of 000_ff3e69ed7fd9cf3c (fruit fly)",
        )

    def with_(self, **changes) -> "Morphology":
        """A copy with some fields changed."""
        return replace(self, **changes)

    # --- planform -------------------------------------------------------------------
    @property
    def beta_pq(self) -> tuple[float, float]:
        """Ellington's beta-chord exponents ``(p, q)`` from ``r1_hat``, ``r2_hat``."""
        r1, r2 = self.r1_hat, self.r2_hat
        s = r1 * (1 - r1) / (r2 ** 2 - r1 ** 2) - 1
        return r1 * s, (1 - r1) * s

    def chord(self, r_hat):
        """Chord length [m] at ``r_hat = r/R`` (array-like in [0, 1])."""
        p, q = self.beta_pq
        r_hat = np.asarray(r_hat, dtype=float)
        log_b = _log_beta(p, q)
        with np.errstate(divide="ignore"):
            return self.c_bar * np.exp((p - 1) * np.log(r_hat) + (q - 1) * np.log1p(-r_hat) - log_b)

    def chord_moment(self, a: float, b: int) -> float:
        """Closed form of ``int_0^R r^a c(r)^b dr`` [m^(a+b+1)] for the beta chord."""
        p, q = self.beta_pq
        x, y = a + b * (p - 1) + 1, b * (q - 1) + 1
        if x <= 0 or y <= 0:
            raise ValueError(f"chord moment (a={a}, b={b}) diverges for p={p:.4f}, q={q:.4f}")
        return self.R ** (a + 1) * self.c_bar ** b * math.exp(_log_beta(x, y) - b * _log_beta(p, q))

    # --- scales ---------------------------------------------------------------------
    @property
    def torque_scale(self) -> float:
        """``I_xx f^2`` [N m]: the paper's scale of every dimensionless torque (Eq. 35)."""
        return self.I_xx * self.f ** 2

    @property
    def weight(self) -> float:
        """Insect weight ``m_body g`` [N]."""
        return self.m_body * G_ACCEL

    @property
    def resonant_k_s(self) -> float:
        """Stroke stiffness coefficient of resonance at the drive, ``(2 pi)^2 I_zz / I_xx``."""
        return (2 * math.pi) ** 2 * self.I_zz / self.I_xx
