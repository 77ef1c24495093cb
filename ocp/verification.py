"""Whether a candidate periodic orbit counts: stable with a margin and reached from rest.

The paper's results are transients from rest, so an orbit counts only when its Floquet
multipliers are within ``1 - stability_margin`` and a transient from rest at the same
coefficients lands on it (L and PL within a relative tolerance). The stiffness optimizer
(:mod:`ocp.optimize.stiffness`), the GA + Nelder-Mead baseline (:mod:`ocp.optimize.baseline`) and the
identification (:mod:`ocp.identify`) judge their orbits with :func:`judge`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class Verification:
    """The tests a candidate orbit must pass before it counts (stability, reached from rest).

    Attributes
    ----------
    accepted : bool
        Stable with the margin AND the transient from rest lands on it.
    verdict : str
        "accepted" or "rejected: <why>".
    residual : float
        CVODES-re-integrated periodicity residual ``max |x(t0 + 1) - x(t0)|`` [rad, rad/wb].
    floquet : FloquetResult or None
    transient : SimulationResult or None
        The check transient from rest at the candidate's stiffnesses.
    """

    accepted: bool
    verdict: str
    residual: float = math.nan
    floquet: object = None
    transient: object = None


def judge(L: float, PL: float, residual: float, floquet, transient, stability_margin: float,
          transient_rtol: float) -> Verification:
    """Does a candidate orbit count? Stable with the margin and reached from rest.

    Parameters
    ----------
    L, PL : float
        The candidate orbit's lift-to-weight ratio [-] and power loading [s/m].
    residual : float
        Its CVODES periodicity residual (recorded, not judged here).
    floquet : FloquetResult or None
        Accepted only when ``max_modulus <= 1 - stability_margin``.
    transient : SimulationResult or None
        The transient from rest at the same coefficients; accepted only when it succeeded and
        its L and PL are within ``transient_rtol`` (relative) of the orbit's.
    """
    limit = 1.0 - stability_margin
    why = []
    if floquet is None:
        why.append("no Floquet multipliers")
    elif not floquet.max_modulus <= limit:
        why.append(f"unstable (max |mu| = {floquet.max_modulus:.3g} > {limit:g})")
    if transient is None or not transient.success:
        why.append(f"transient from rest {getattr(transient, 'status', 'not run')}")
    else:
        gap = max(relative_gap(transient.L, L), relative_gap(transient.PL, PL))
        if not gap <= transient_rtol:
            why.append(f"the transient from rest lands elsewhere (L {transient.L:.4g} vs {L:.4g}, PL "
                       f"{transient.PL:.4g} vs {PL:.4g}: {100 * gap:.2g} % > {100 * transient_rtol:g} %)")
    verdict = "accepted" if not why else "rejected: " + "; ".join(why)
    return Verification(not why, verdict, residual, floquet, transient)


def relative_gap(a: float, b: float) -> float:
    """|a - b| / max(|b|, 1e-12)."""
    return abs(a - b) / max(abs(b), 1e-12)
