"""Whether a candidate periodic orbit counts: stable with a margin and reached from rest.

The paper's results are transients from rest, so an orbit counts only when its Floquet
multipliers are within ``1 - stability_margin`` and a transient from rest at the same
coefficients lands on it (L and PL within a relative tolerance). The stiffness optimizer
(:mod:`ocp.optimize.stiffness`), the GA + Nelder-Mead baseline (:mod:`ocp.optimize.baseline`), CMA-ES
(:mod:`ocp.optimize.cmaes`) and the identification (:mod:`ocp.identify`) judge their orbits with
:func:`judge`, each with its :class:`VerificationOptions` (the one home of those settings: each
method's options hold one as their ``verification`` field).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from ocp.analysis import Analysis
from ocp.simulate.shooting import ShootingOptions, SimulationResult

if TYPE_CHECKING:  # ocp.periodic imports this module
    from ocp.periodic.floquet import FloquetResult


REFINE_TOL = 1e-6
"""CVODES periodicity residual a reported cycle must meet [rad, rad per wingbeat]: the default of
``VerificationOptions.refine_tol`` and of ``ocp.periodic.problem.refine_by_shooting``."""


@dataclass(frozen=True)
class VerificationOptions:
    """How a reported point is verified, the same for every method that holds one.

    Attributes
    ----------
    stability_margin : float
        An orbit counts only when every Floquet multiplier has ``|mu| <= 1 - stability_margin``
        [-], in [0, 1). Default 0.02: a multiplier of 0.98 still halves a perturbation in ~34
        wingbeats, about the 30 wingbeats the paper's transient runs before it averages;
        closer to 1 the wing would not settle on the orbit within the transient (the transient
        test then rejects it anyway).
    transient_rtol : float
        An orbit counts only when the transient from rest (``transient``) gives L and PL within
        this relative difference of the orbit's [-] (default 1 %): the paper's results are
        transients from rest, so an orbit the wing does not reach from rest is no answer.
    transient : ShootingOptions or None
        The transient from rest of the check. None (default): the method's own. The collocation
        optimizer and the identification have no transient of their own and run
        ``ShootingOptions()`` (the paper's: 40 wingbeats, the last 10 averaged); the GA +
        Nelder-Mead baseline and CMA-ES verify on the CVODES transient their evaluations run
        (``GANelderMeadOptions.shooting``, ``CMAESOptions.sweep.shooting``), so the reported
        point's transient is the run of its evaluation. Whoever holds these options gives the
        transient its own ``Analysis`` (:meth:`measured_by`).
    refine_tol : float
        The CVODES-re-integrated periodicity residual a reported orbit must meet [rad, rad per
        wingbeat], read by the methods that refine their orbits: the collocation optimizer (the
        target of its shooting refinement, a row above it says so) and the identification (an
        orbit above it is rejected). The GA and CMA-ES find their orbit by single shooting at
        fixed coefficients and record its residual without judging it.
    """

    stability_margin: float = 0.02
    transient_rtol: float = 0.01
    transient: ShootingOptions | None = None
    refine_tol: float = REFINE_TOL

    def __post_init__(self):
        if not (0 <= self.stability_margin < 1):
            raise ValueError(f"VerificationOptions.stability_margin must lie in [0, 1), got {self.stability_margin!r}")
        for name in ("transient_rtol", "refine_tol"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"VerificationOptions.{name} must be a positive number, got {v!r}")
        if self.transient is not None and not isinstance(self.transient, ShootingOptions):
            raise ValueError(f"VerificationOptions.transient must be a ShootingOptions or None, "
                             f"got {type(self.transient).__name__}")

    def measured_by(self, analysis: Analysis, transient: ShootingOptions | None = None) -> "VerificationOptions":
        """These options with the check transient measured by ``analysis`` (the holder's, so the
        check measures what the method measures); ``transient`` stands in where ``self.transient``
        is None (None: it stays None, the method's own). ``self`` when nothing changes."""
        tr = self.transient if self.transient is not None else transient
        if tr is None:
            return self
        tr = tr if tr.analysis == analysis else replace(tr, analysis=analysis)
        return self if tr is self.transient else replace(self, transient=tr)

    def judge(self, L: float, PL: float, residual: float, floquet, transient) -> "Verification":
        """:func:`judge` with this ``stability_margin`` and ``transient_rtol``."""
        return judge(L, PL, residual, floquet, transient, self.stability_margin, self.transient_rtol)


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
    floquet: FloquetResult | None = None
    transient: SimulationResult | None = None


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
