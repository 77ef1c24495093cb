"""When the wing reverses: stroke and pitch reversals of a periodic wingbeat, and their timing.

A stroke reversal is an extremum of the stroke angle phi (dphi/dt = 0): ``"dorsal"`` at a maximum
of phi, ``"ventral"`` at a minimum. A pitch reversal is a zero of the pitch angle psi, where the
wing passes through the vertical (angle of attack 90 deg, psi = 0 in the convention where psi is
measured from the vertical). The wing rotates in advance when it pitches through the vertical
before the stroke reverses; :func:`reversal_lead` measures that lead in degrees of the cycle.

All functions take a record of uniformly spaced samples that covers whole periods (end point
excluded, as for a discrete Fourier transform), so that the signal is its own periodic
continuation. They interpolate it with its trigonometric (Fourier) interpolant, differentiate
that exactly, and locate roots on it to machine precision. Pure numpy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Reversals", "ReversalLead", "stroke_reversals", "pitch_reversals", "reversal_lead",
           "first_harmonic"]


@dataclass(frozen=True)
class Reversals:
    """Reversal instants found in a periodic record.

    Attributes
    ----------
    times : ndarray (n,)
        Times of the reversals, in the unit of the input ``t``, in ``[t[0], t[0] + record)``,
        increasing.
    kinds : tuple of str (n,)
        ``"dorsal"`` / ``"ventral"`` (phi maximum / minimum) for stroke reversals;
        ``"rising"`` / ``"falling"`` (psi crossing zero upwards / downwards) for pitch reversals.
    values : ndarray (n,)
        The angle at the reversal (phi's extremum, or 0 for psi), in the unit of the input.
    record : float
        Length of the record, ``N dt``, in the unit of ``t``.
    """

    times: np.ndarray
    kinds: tuple
    values: np.ndarray
    record: float


@dataclass(frozen=True)
class ReversalLead:
    """Lead of the pitch reversals over the stroke reversals, and the first harmonics.

    Leads are in degrees of the wingbeat cycle (360 per period), positive when the pitch
    reversal comes BEFORE the stroke reversal (advanced rotation), negative when after
    (delayed rotation). First harmonics use the basis ``y = c0 + A sin(2 pi t / T + gamma)``
    (``ocp.fourier.fit_fourier``'s ``"sin"`` basis, Table IV's), with the phase referred to
    ``t = 0`` of the input time.

    Attributes
    ----------
    period : float
        Wingbeat period T, in the unit of ``t``.
    stroke_times : ndarray (n,)
        Times of the stroke reversals.
    stroke_kinds : tuple of str (n,)
        ``"dorsal"`` or ``"ventral"`` for each.
    pitch_times : ndarray (n,)
        Time of the pitch reversal nearest to each stroke reversal (on the periodic record; it
        may lie outside ``[t[0], t[0] + record)`` by up to half a record).
    lead_deg : ndarray (n,)
        ``360 (stroke_time - pitch_time) / T`` for each stroke reversal [deg].
    mean_lead_deg, dorsal_lead_deg, ventral_lead_deg : float
        Mean lead over all stroke reversals, over the dorsal ones and over the ventral ones [deg].
    phi_amp, psi_amp : float
        First-harmonic amplitudes A of phi and psi, in the unit of the input angles.
    phi_phase_deg, psi_phase_deg : float
        First-harmonic phases gamma [deg, in (-180, 180]].
    delta_psi_deg : float
        ``psi_phase_deg - phi_phase_deg`` wrapped to (-180, 180] [deg] (Table IV's delta_psi).
    first_harmonic_lead_deg : float
        The lead the two first harmonics alone would give, ``delta_psi + 90`` wrapped to
        (-90, 90] [deg] (for pure harmonics and no pitch offset it equals ``mean_lead_deg``).
    """

    period: float
    stroke_times: np.ndarray
    stroke_kinds: tuple
    pitch_times: np.ndarray
    lead_deg: np.ndarray
    mean_lead_deg: float
    dorsal_lead_deg: float
    ventral_lead_deg: float
    phi_amp: float
    phi_phase_deg: float
    psi_amp: float
    psi_phase_deg: float
    delta_psi_deg: float
    first_harmonic_lead_deg: float


class _Periodic:
    """Trigonometric interpolant of N uniform samples over one record (of one or more periods)."""

    def __init__(self, t, y):
        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float)
        if t.ndim != 1 or y.shape != t.shape:
            raise ValueError(f"t and the angle must be 1-D arrays of the same length, got {t.shape} and {y.shape}")
        if len(t) < 8:
            raise ValueError(f"need at least 8 samples, got {len(t)}")
        dt = np.diff(t)
        if not np.all(dt > 0) or np.ptp(dt) > 1e-6 * dt.mean():
            raise ValueError("t must be uniformly spaced and increasing")
        if not np.all(np.isfinite(y)):
            raise ValueError("the angle has non-finite samples")
        self.t0 = float(t[0])
        self.n = len(t)
        self.dt = float(dt.mean())
        self.record = self.n * self.dt
        c = np.fft.rfft(y) / self.n
        weight = np.full(len(c), 2.0)              # y = sum_m w_m Re(c_m e^{i m x}), x = 2 pi (t - t0) / record
        weight[0] = 1.0
        if self.n % 2 == 0:
            weight[-1] = 1.0                       # the Nyquist term is real, counted once
        self.coef = c * weight
        self.m = np.arange(len(c))
        self.samples = y

    def __call__(self, t, order: int = 0):
        """The interpolant's ``order``-th time derivative at times t (unit of the angle per unit of t^order)."""
        x = 2 * math.pi * (np.asarray(t, dtype=float) - self.t0) / self.record
        k = 2 * math.pi * self.m / self.record
        terms = self.coef * (1j * k) ** order
        return np.real(np.exp(1j * np.multiply.outer(x, self.m)) @ terms)

    def sampled(self, order: int):
        """The interpolant's derivative at the samples themselves (exact, via the inverse FFT)."""
        if order == 0:
            return self.samples
        return self(self.t0 + self.dt * np.arange(self.n), order)

    def roots(self, order: int):
        """Sign changes of the ``order``-th derivative: times (in [t0, t0 + record)) and directions (+1 up, -1 down)."""
        g = self.sampled(order)
        nxt = np.roll(g, -1)
        prev = np.roll(g, 1)
        on_sample = np.flatnonzero((g == 0) & (prev * nxt < 0))          # crosses exactly at a sample
        between = np.flatnonzero(g * nxt < 0)
        times = [self.t0 + i * self.dt for i in on_sample]
        dirs = [1 if nxt[i] > 0 else -1 for i in on_sample]
        for i in between:
            times.append(self._refine(order, self.t0 + i * self.dt, g[i], self.t0 + (i + 1) * self.dt, nxt[i]))
            dirs.append(1 if nxt[i] > g[i] else -1)
        times = np.array(times, dtype=float)
        # a root in the last interval may round to the record's end: fold it back
        times = np.where(times >= self.t0 + self.record, times - self.record, times)
        idx = np.argsort(times)
        return times[idx], np.array(dirs, dtype=int)[idx]

    def _refine(self, order, a, fa, b, fb):
        """Root of the ``order``-th derivative in [a, b], given fa fb < 0 (Illinois regula falsi)."""
        tol = 1e-13 * self.dt
        side = 0
        c_old = a
        for _ in range(200):
            c = (a * fb - b * fa) / (fb - fa)
            fc = float(self(c, order))
            if fc == 0.0 or abs(c - c_old) < tol:
                return c
            c_old = c
            if fc * fb > 0:                        # c replaces b
                b, fb = c, fc
                if side == -1:
                    fa /= 2                        # Illinois: halve the end that stays
                side = -1
            else:                                  # c replaces a
                a, fa = c, fc
                if side == 1:
                    fb /= 2
                side = 1
        return c


def stroke_reversals(t, phi) -> Reversals:
    """Stroke reversals: the times where dphi/dt changes sign.

    Parameters
    ----------
    t : array (N,)
        Uniformly spaced sample times covering whole periods, end point excluded (any time unit).
    phi : array (N,)
        Stroke angle (any angle unit: rad or deg).

    Returns
    -------
    Reversals
        ``"dorsal"`` where phi has a maximum (dphi/dt goes from + to -), ``"ventral"`` at a minimum;
        ``values`` is phi there.
    """
    f = _Periodic(t, phi)
    times, dirs = f.roots(order=1)
    kinds = tuple("dorsal" if d < 0 else "ventral" for d in dirs)
    return Reversals(times, kinds, f(times) if len(times) else np.zeros(0), f.record)


def pitch_reversals(t, psi) -> Reversals:
    """Pitch reversals: the times where psi crosses zero (the wing passes through the vertical).

    Parameters
    ----------
    t : array (N,)
        Uniformly spaced sample times covering whole periods, end point excluded (any time unit).
    psi : array (N,)
        Pitch angle measured from the vertical (psi = 0 at an angle of attack of 90 deg), any angle unit.

    Returns
    -------
    Reversals
        ``"rising"`` where psi crosses zero upwards, ``"falling"`` downwards; ``values`` are zeros.
    """
    f = _Periodic(t, psi)
    times, dirs = f.roots(order=0)
    kinds = tuple("rising" if d > 0 else "falling" for d in dirs)
    return Reversals(times, kinds, np.zeros(len(times)), f.record)


def first_harmonic(t, y, period: float) -> tuple[float, float, float]:
    """Least-squares ``y ~ c0 + A sin(2 pi t / period + gamma)``.

    Parameters
    ----------
    t, y : array (N,)
        Samples (time in any unit, y in any unit).
    period : float
        The period of the harmonic, in the unit of t.

    Returns
    -------
    (c0, A, gamma_deg)
        Constant and amplitude (unit of y, A >= 0) and phase [deg, in (-180, 180]], referred to t = 0.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    x = 2 * math.pi * t / period
    basis = np.column_stack([np.ones_like(x), np.sin(x), np.cos(x)])
    (c0, a, b), *_ = np.linalg.lstsq(basis, y, rcond=None)
    # A sin(x + g) = A cos g sin x + A sin g cos x
    return float(c0), float(math.hypot(a, b)), _wrap(math.degrees(math.atan2(b, a)))


def _wrap(a, half=180.0):
    """Angle [deg] wrapped to (-half, half]."""
    full = 2 * half
    return float(-((-a + half) % full - half)) + 0.0      # + 0.0: no negative zero


def reversal_lead(t, phi, psi, period: float | None = None) -> ReversalLead:
    """Lead of pitch reversal over stroke reversal, at each stroke reversal and on average.

    Parameters
    ----------
    t : array (N,)
        Uniformly spaced sample times covering whole periods, end point excluded (any time unit).
    phi, psi : array (N,)
        Stroke angle and pitch angle from the vertical, in the same angle unit (rad or deg).
    period : float, optional
        Wingbeat period in the unit of t. Default: the record length over the number of dorsal
        reversals (one dorsal and one ventral reversal per wingbeat).

    Returns
    -------
    ReversalLead
        For each stroke reversal, ``360 (t_stroke - t_pitch) / period`` [deg] with t_pitch the
        nearest pitch reversal on the periodic record (positive: the wing pitches through the
        vertical before the stroke reverses, advanced rotation), the mean leads, and the
        first-harmonic amplitudes and phases of phi and psi.

    Raises
    ------
    ValueError
        If the stroke does not reverse, dorsal and ventral reversals do not alternate in equal
        numbers, or psi never crosses zero.
    """
    strokes = stroke_reversals(t, phi)
    pitches = pitch_reversals(t, psi)
    n_dorsal = strokes.kinds.count("dorsal")
    if n_dorsal == 0 or n_dorsal != strokes.kinds.count("ventral"):
        raise ValueError(f"need equal numbers of dorsal and ventral stroke reversals, got "
                         f"{n_dorsal} and {strokes.kinds.count('ventral')}")
    if any(a == b for a, b in zip(strokes.kinds, strokes.kinds[1:])):
        raise ValueError("dorsal and ventral stroke reversals do not alternate")
    if len(pitches.times) == 0:
        raise ValueError("psi never crosses zero: no pitch reversal")
    record = strokes.record
    T = record / n_dorsal if period is None else float(period)
    # nearest pitch reversal on the periodic record: differences wrapped to [-record/2, record/2)
    diff = strokes.times[:, None] - pitches.times[None, :]
    diff = (diff + record / 2) % record - record / 2
    nearest = np.argmin(np.abs(diff), axis=1)
    lag = diff[np.arange(len(strokes.times)), nearest]
    lead = 360.0 * lag / T
    kinds = np.array(strokes.kinds)
    c_phi, a_phi, g_phi = first_harmonic(t, phi, T)
    c_psi, a_psi, g_psi = first_harmonic(t, psi, T)
    delta = _wrap(g_psi - g_phi)
    return ReversalLead(
        period=T, stroke_times=strokes.times, stroke_kinds=strokes.kinds, pitch_times=strokes.times - lag,
        lead_deg=lead, mean_lead_deg=float(lead.mean()),
        dorsal_lead_deg=float(lead[kinds == "dorsal"].mean()), ventral_lead_deg=float(lead[kinds == "ventral"].mean()),
        phi_amp=a_phi, phi_phase_deg=g_phi, psi_amp=a_psi, psi_phase_deg=g_psi, delta_psi_deg=delta,
        first_harmonic_lead_deg=_wrap(delta + 90.0, half=90.0),
    )
