"""Where the wing is: tip path and chord cross-sections in the body frame, for plots.

Wing points are ``(0, r, z)`` in the wing frame (span along y, chord along z, the chord on
the ``Conventions.chord_side`` of the pitch axis) and ``R(q) @ (0, r, z)`` in the body frame
(:func:`dynamics.frames.rotation_matrix`). Everything here is geometry of the angles alone:
symbolic functions of ``q = (phi, theta, psi)`` and numeric wrappers that take sampled states.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from . import frames
from .conventions import Conventions
from .morphology import Morphology


def wing_point(q, r, z, sequence: str = "zxy"):
    """Body-frame position [m] (CasADi 3-vector) of the wing point ``(0, r, z)`` [m]."""
    return frames.rotation_matrix(q, sequence) @ ca.vertcat(0, r, z)


def stroke_tangent(q):
    """Unit horizontal vector of increasing stroke angle, ``d/dphi`` of ``Rz(phi) e_y``."""
    return ca.vertcat(-ca.cos(q[0]), -ca.sin(q[0]), 0)


def chord_ends(morph: Morphology, conv: Conventions, r: float) -> tuple[float, float]:
    """Wing-frame z [m] of the leading and trailing edges at span ``r`` [m from the stroke axis].

    The pitch axis (z = 0) lies ``x0`` chords behind the leading edge (``Morphology.pitch_axis``
    at ``(r - r0) / R``); the chord runs towards ``chord_side``.
    """
    r_hat = (r - morph.r0) / morph.R
    c = float(morph.chord(r_hat))
    x0 = float(morph.pitch_axis(r_hat))
    sigma = conv.chord_side
    return -sigma * x0 * c, sigma * (1.0 - x0) * c


def _angles(x) -> np.ndarray:
    """The angle rows ``(phi, theta, psi)`` of states ``x`` (6 or 3 rows, N columns) [rad]."""
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] not in (3, 6):
        raise ValueError(f"x must have 3 or 6 rows (phi, theta, psi[, rates]), got shape {x.shape}")
    if not np.all(np.isfinite(x[:3])):
        raise ValueError("x must hold finite angles")
    return x[:3]


def _evaluate(expr_of_q, q_samples: np.ndarray) -> np.ndarray:
    q = ca.SX.sym("q", 3)
    fun = ca.Function("geometry", [q], [expr_of_q(q)])
    return np.array(fun.map(q_samples.shape[1])(q_samples))


def tip_path(x, model) -> np.ndarray:
    """Wing-tip position in the body frame, ``R(q) @ (0, r0 + R, 0)``.

    Parameters
    ----------
    x : array (6, N) or (3, N)
        States or angles (phi, theta, psi) [rad].
    model : dynamics.Model
        Gives the wing length and the Euler sequence.

    Returns
    -------
    ndarray (3, N)
        Tip (X forward, Y out along the wing at rest, Z up) [m].
    """
    q = _angles(x)
    R, seq = model.morphology.tip_radius, model.conventions.euler_sequence
    return _evaluate(lambda s: wing_point(s, R, 0.0, seq), q)


@dataclass(frozen=True)
class ChordSnapshots:
    """Chord cross-sections at one span station, in the plane (stroke arc, vertical).

    The horizontal coordinate of a wing point is the arc ``r phi`` of the span station plus
    the point's offset along the local stroke direction (:func:`stroke_tangent`); the
    vertical is body Z. The chord keeps its true length ``chord`` whenever theta = 0 (it then
    lies in that plane); deviation tilts it out of the plane and shortens its projection.

    Attributes
    ----------
    r : float
        Span station [m from the stroke axis].
    chord : float
        Chord length there [m].
    leading_edge, trailing_edge : ndarray (2, N)
        (arc [m], vertical [m]) of the two ends of the chord.
    """

    r: float
    chord: float
    leading_edge: np.ndarray
    trailing_edge: np.ndarray


def chord_snapshots(x, model, r_hat: float | None = None) -> ChordSnapshots:
    """Chord cross-sections of sampled states at span ``r0 + r_hat * R`` (default ``r_hat = r2_hat``).

    Parameters
    ----------
    x : array (6, N) or (3, N)
        States or angles (phi, theta, psi) [rad].
    model : dynamics.Model
    r_hat : float, optional
        Span station as a fraction of the wing length from its root, in (0, 1].

    Returns
    -------
    ChordSnapshots
    """
    morph, conv = model.morphology, model.conventions
    r_hat = morph.r2_hat if r_hat is None else float(r_hat)
    if not 0 < r_hat <= 1:
        raise ValueError(f"r_hat must lie in (0, 1], got {r_hat!r}")
    q = _angles(x)
    r = morph.r0 + r_hat * morph.R
    z_le, z_te = chord_ends(morph, conv, r)
    seq = conv.euler_sequence

    def plane(qs, z):
        offset = wing_point(qs, 0.0, z, seq)  # chord offset from the span-axis point
        e_z = ca.DM([0, 0, 1])
        return ca.vertcat(r * qs[0] + ca.dot(offset, stroke_tangent(qs)),
                          ca.dot(wing_point(qs, r, z, seq), e_z))

    le = _evaluate(lambda s: plane(s, z_le), q)
    te = _evaluate(lambda s: plane(s, z_te), q)
    return ChordSnapshots(r=r, chord=abs(z_te - z_le),
                          leading_edge=le, trailing_edge=te)
