"""Prescribed kinematics: some of the three Euler angles given as functions of time.

A :class:`Prescription` gives any subset of stroke ``phi``, deviation ``theta`` and rotation
``psi`` as periodic Fourier series of the dimensionless time ``t_hat = f t`` (one wingbeat =
1), in rad; the other angles stay passive. :func:`dynamics.build_model` takes one
(``prescribed=``) and then builds the same six-state model with two changes:

- every expression (aerodynamics, inertia, gravity, outputs) reads a prescribed angle and its
  rate from the series, never from the state, and the passive accelerations solve the passive
  rows of the equations of motion with the prescribed accelerations moved to the right:
  ``M_ff q_f'' = forcing_f - M_fp q_p''(t)``;
- the prescribed states follow the series, ``q' = q_p'(t) + kappa (q_p(t) - q)`` and
  ``dq' = q_p''(t) + kappa (q_p'(t) - dq)`` with :data:`TRACKING_RATE` kappa, so that
  they equal the series whenever they start on it and reach it from any start. A periodic
  orbit is then unique in those states too (a shooting or collocation solve is well posed),
  and their Floquet multipliers are ``exp(-kappa)`` (about 2e-9): the multipliers near or
  beyond the unit circle are the passive part's. The passive equations do not depend on
  the prescribed states, so the monodromy matrix is block diagonal and the passive block's
  eigenvalues are exactly the passive part's multipliers.

Sources of a prescription: Fourier coefficients (:meth:`Prescription.fourier`), periodic
samples, e.g. from a CSV (:meth:`Prescription.from_samples`, :meth:`Prescription.from_csv`:
a least-squares Fourier series of the samples), or a Table IV column of the paper
(``studies`` builds it, since the table is the paper's data).
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

ANGLES = ("phi", "theta", "psi")
"""The Euler angles in state order: stroke, deviation, rotation."""
TRACKING_RATE = 20.0
"""kappa [per wingbeat]: how fast a prescribed state returns to its series (module docstring).
Its Floquet multiplier is exp(-kappa) = 2.1e-9, far inside the 0.98 stability margin; an
explicit integrator needs a step below about 2.8 / kappa = 0.14 wingbeat for it, which every
integrator of ``ocp`` takes anyway."""


@dataclass(frozen=True)
class AngleSeries:
    """One angle as ``c0 + sum_n (a_n cos(2 pi n t) + b_n sin(2 pi n t))``, t in wingbeats.

    Attributes
    ----------
    constant : float
        c0 [rad].
    cos, sin : tuple of float
        a_n and b_n [rad] for n = 1..N (equal lengths).
    """

    constant: float
    cos: tuple
    sin: tuple

    def __post_init__(self):
        object.__setattr__(self, "cos", tuple(float(v) for v in self.cos))
        object.__setattr__(self, "sin", tuple(float(v) for v in self.sin))
        object.__setattr__(self, "constant", float(self.constant))
        if len(self.cos) != len(self.sin):
            raise ValueError(f"AngleSeries needs as many cosine as sine coefficients, got {len(self.cos)} and "
                             f"{len(self.sin)}")
        if not all(math.isfinite(v) for v in (self.constant, *self.cos, *self.sin)):
            raise ValueError("AngleSeries coefficients must be finite numbers")

    @classmethod
    def harmonic(cls, constant: float, amplitude: float, phase: float, n: int = 1,
                 basis: str = "cos") -> "AngleSeries":
        """``constant + amplitude basis(2 pi n t + phase)`` [rad] (Table IV's form)."""
        if basis not in ("sin", "cos"):
            raise ValueError(f"basis must be 'sin' or 'cos', got {basis!r}")
        if not (isinstance(n, (int, np.integer)) and n >= 1):
            raise ValueError(f"harmonic number must be a positive integer, got {n!r}")
        a, b = np.zeros(n), np.zeros(n)
        if basis == "cos":  # A cos(x + g) = A cos g cos x - A sin g sin x
            a[n - 1], b[n - 1] = amplitude * math.cos(phase), -amplitude * math.sin(phase)
        else:               # A sin(x + g) = A sin g cos x + A cos g sin x
            a[n - 1], b[n - 1] = amplitude * math.sin(phase), amplitude * math.cos(phase)
        return cls(constant, tuple(a), tuple(b))

    @property
    def n_harmonics(self) -> int:
        return len(self.cos)

    def derivatives(self, t):
        """``(q, q', q'')`` at ``t`` [wingbeats]: rad, rad per wingbeat, rad per wingbeat^2.

        ``t`` may be a CasADi expression (then so are the results) or a float / array.
        """
        symbolic = isinstance(t, (ca.SX, ca.MX))
        cos, sin = (ca.cos, ca.sin) if symbolic else (np.cos, np.sin)
        q, dq, ddq = self.constant + 0 * t, 0 * t, 0 * t
        for n, (a, b) in enumerate(zip(self.cos, self.sin), start=1):
            w = 2 * math.pi * n
            c, s = cos(w * t), sin(w * t)
            q = q + a * c + b * s
            dq = dq + w * (-a * s + b * c)
            ddq = ddq - w ** 2 * (a * c + b * s)
        return q, dq, ddq

    def __call__(self, t):
        return self.derivatives(np.asarray(t, dtype=float))[0]

    def to_dict(self) -> dict:
        return {"constant": self.constant, "cos": list(self.cos), "sin": list(self.sin)}


@dataclass(frozen=True)
class Prescription:
    """Which angles are prescribed, and how (module docstring).

    Attributes
    ----------
    series : tuple of (name, AngleSeries)
        The prescribed angles among :data:`ANGLES`, in state order.
    source : str
        Where the motion comes from (not part of equality).
    """

    series: tuple
    source: str = field(default="", compare=False)

    def __post_init__(self):
        items = dict(self.series.items()) if isinstance(self.series, dict) else dict(self.series)
        bad = [n for n in items if n not in ANGLES]
        if bad:
            raise ValueError(f"prescribed angles must be among {ANGLES}, got {bad}")
        if not items:
            raise ValueError("a Prescription needs at least one prescribed angle; "
                             "without one, build the model without prescribed=")
        for name, s in items.items():
            if not isinstance(s, AngleSeries):
                raise TypeError(f"the series of {name!r} must be an AngleSeries, got {type(s).__name__}")
        object.__setattr__(self, "series", tuple((n, items[n]) for n in ANGLES if n in items))

    @classmethod
    def fourier(cls, source: str = "", **angles) -> "Prescription":
        """From keyword arguments ``phi=AngleSeries(...)`` etc."""
        return cls(tuple(angles.items()), source)

    @classmethod
    def held(cls, *angles, source: str = "") -> "Prescription":
        """The named angles held at zero at all times (a constraint, the limit of an infinitely stiff
        spring): e.g. ``Prescription.held("theta")``, a wing without deviation."""
        if not angles:
            raise ValueError(f"Prescription.held needs at least one angle among {ANGLES}")
        return cls(tuple((a, AngleSeries(0.0, (), ())) for a in angles),
                   source or f"{', '.join(angles)} held at 0")

    @classmethod
    def from_samples(cls, t, angles: dict, n_harmonics: int = 20, source: str = "") -> "Prescription":
        """Least-squares Fourier series (period 1) of periodic samples.

        Parameters
        ----------
        t : array (N,)
            Sample times [wingbeats], covering whole wingbeats (any phase, any spacing).
        angles : dict
            Angle name -> samples [rad] on ``t``.
        n_harmonics : int
            Harmonics kept; at most (N - 1) // 2 so that the fit is determined.
        """
        t = np.asarray(t, dtype=float).ravel()
        if t.size < 3 or not np.all(np.isfinite(t)):
            raise ValueError("from_samples needs at least 3 finite sample times")
        if not (isinstance(n_harmonics, (int, np.integer)) and 1 <= n_harmonics <= (t.size - 1) // 2):
            raise ValueError(f"n_harmonics must be an integer in [1, {(t.size - 1) // 2}] for {t.size} samples, "
                             f"got {n_harmonics!r}")
        n = np.arange(1, n_harmonics + 1)
        arg = 2 * np.pi * np.outer(t, n)
        A = np.hstack([np.ones((t.size, 1)), np.cos(arg), np.sin(arg)])
        if np.linalg.matrix_rank(A) < A.shape[1]:
            raise ValueError("the sample times do not determine the Fourier series (too few distinct phases "
                             "within the wingbeat); give more samples or fewer harmonics")
        series = {}
        for name, y in angles.items():
            y = np.asarray(y, dtype=float).ravel()
            if y.shape != t.shape or not np.all(np.isfinite(y)):
                raise ValueError(f"the samples of {name!r} must be {t.size} finite numbers, like t")
            coef, *_ = np.linalg.lstsq(A, y, rcond=None)
            series[name] = AngleSeries(coef[0], coef[1:1 + n_harmonics], coef[1 + n_harmonics:])
        return cls(tuple(series.items()), source)

    @classmethod
    def from_csv(cls, path, n_harmonics: int = 20) -> "Prescription":
        """Periodic samples from a CSV file: a column ``t`` [wingbeats] and one or more of
        ``phi_deg, theta_deg, psi_deg`` [deg] (or ``phi_rad`` ...); ``#`` lines are comments."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as err:
            raise ValueError(f"cannot read kinematics file {str(path)!r}: {err}") from None
        lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
        reader = csv.DictReader(lines)
        cols = reader.fieldnames or []
        if "t" not in cols:
            raise ValueError(f"kinematics file {str(path)!r} needs a column 't' [wingbeats]; it has {cols}")
        units = {f"{a}_deg": (a, math.pi / 180) for a in ANGLES} | {f"{a}_rad": (a, 1.0) for a in ANGLES}
        found = [c for c in cols if c in units]
        if not found:
            raise ValueError(f"kinematics file {str(path)!r} needs one of {sorted(units)}; it has {cols}")
        unknown = [c for c in cols if c != "t" and c not in units]
        if unknown:
            raise ValueError(f"kinematics file {str(path)!r}: unknown columns {unknown}; allowed: t, {sorted(units)}")
        rows = list(reader)
        try:
            t = np.array([float(r["t"]) for r in rows])
            angles = {units[c][0]: np.array([float(r[c]) for r in rows]) * units[c][1] for c in found}
        except (TypeError, ValueError) as err:
            raise ValueError(f"kinematics file {str(path)!r}: a value is not a number ({err})") from None
        return cls.from_samples(t, angles, min(n_harmonics, (t.size - 1) // 2), source=str(path))

    # --- what is prescribed ---------------------------------------------------------
    @property
    def angles(self) -> tuple:
        """The prescribed angles, in state order."""
        return tuple(n for n, _ in self.series)

    @property
    def passive(self) -> tuple:
        """The passive angles, in state order."""
        return tuple(n for n in ANGLES if n not in self.angles)

    @property
    def indices(self) -> tuple:
        """State rows (0..2) of the prescribed angles."""
        return tuple(ANGLES.index(n) for n in self.angles)

    def passive_states(self) -> tuple:
        """State indices (0..5) of the passive angles and their rates."""
        rows = [ANGLES.index(n) for n in self.passive]
        return tuple(rows + [r + 3 for r in rows])

    def get(self, name: str) -> AngleSeries:
        for n, s in self.series:
            if n == name:
                return s
        raise KeyError(f"{name!r} is not prescribed (prescribed: {', '.join(self.angles)})")

    def freeing(self, *names) -> "Prescription | None":
        """A copy with ``names`` passive instead (None when nothing stays prescribed)."""
        bad = [n for n in names if n not in self.angles]
        if bad:
            raise ValueError(f"cannot free {bad}: not prescribed (prescribed: {', '.join(self.angles)})")
        kept = tuple((n, s) for n, s in self.series if n not in names)
        return Prescription(kept, self.source) if kept else None

    def state(self, t: float = 0.0) -> np.ndarray:
        """The prescribed angles and rates at ``t`` in a six-state vector (passive entries 0)."""
        x = np.zeros(6)
        for name, s in self.series:
            i = ANGLES.index(name)
            q, dq, _ = s.derivatives(float(t))
            x[i], x[i + 3] = float(q), float(dq)
        return x

    def samples(self, t) -> dict:
        """Angle name -> ``(q, q', q'')`` arrays on ``t`` [wingbeats]."""
        t = np.asarray(t, dtype=float)
        return {n: s.derivatives(t) for n, s in self.series}

    def to_dict(self) -> dict:
        return {"angles": {n: s.to_dict() for n, s in self.series}, "source": self.source}

    @classmethod
    def from_dict(cls, data: dict) -> "Prescription":
        try:
            series = tuple((n, AngleSeries(**s)) for n, s in data["angles"].items())
        except (KeyError, TypeError, AttributeError) as err:
            raise ValueError(f"a Prescription dict needs 'angles': {{name: {{constant, cos, sin}}}} ({err})") from None
        return cls(series, data.get("source", ""))


def apply(prescription: Prescription, x, t):
    """The substitutions and state derivatives that prescribe the angles (module docstring).

    Parameters
    ----------
    prescription : Prescription
    x : casadi SX (6,)
        The state symbol.
    t : casadi SX
        The time symbol [wingbeats].

    Returns
    -------
    x_used : casadi SX (6,)
        The state as the physics reads it: prescribed entries replaced by the series.
    ddq_prescribed : dict
        State row (0..2) -> ``q_p''(t)`` [rad per wingbeat^2].
    xdot_prescribed : dict
        State index (0..5) -> its derivative (tracking the series at rate kappa).
    """
    entries = [x[i] for i in range(6)]
    ddq, xdot = {}, {}
    for name, s in prescription.series:
        i = ANGLES.index(name)
        q, dq, acc = s.derivatives(t)
        entries[i], entries[i + 3] = q, dq
        ddq[i] = acc
        xdot[i] = dq + TRACKING_RATE * (q - x[i])
        xdot[i + 3] = acc + TRACKING_RATE * (dq - x[i + 3])
    return ca.vertcat(*entries), ddq, xdot
