"""What a continuation run reports: points of a branch, the bifurcations on it, their confirmation.

Typed, frozen records (their arrays are not copied: treat them as read-only). A
:class:`Branch` is the ordered list of :class:`BranchPoint` (the computed points and the
located bifurcation points, by arclength), its :class:`Bifurcation` records and an
``ocp.status.Outcome`` saying whether the parameter range was covered. ``Branch.rows()`` and
``Branch.bifurcation_rows()`` flatten them to dicts (one per point / bifurcation) for tables;
``Branch.frame()`` is the same as a pandas DataFrame.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ocp.status import Outcome

KINDS = ("fold", "branch_point", "period_doubling", "torus")
"""Bifurcations detected along a branch of periodic orbits (:mod:`ocp.continuation.bifurcations`):
a real multiplier through +1 where the branch turns back (fold) or where it does not (branch
point), a real multiplier through -1 (period doubling), a complex pair through the unit circle
(torus, Neimark-Sacker)."""
CIRCLE_TOL = 1e-6
"""How far a multiplier may lie outside the unit circle and still count as on it [-]: the
neutral multipliers of a conservative system (the undamped Mathieu equation) are on the circle
to the integrator's tolerance, and count as stable (not asymptotically)."""


def count_outside(multipliers, tol: float = CIRCLE_TOL) -> int:
    """How many multipliers lie outside the unit circle by more than ``tol``."""
    return int(np.sum(np.abs(np.asarray(multipliers)) > 1.0 + tol))


class _Multiplied:
    """What a record with ``multipliers`` (an orbit's Floquet multipliers) derives from them."""

    @property
    def max_modulus(self) -> float:
        return float(np.max(np.abs(self.multipliers))) if self.multipliers.size else math.nan

    @property
    def n_unstable(self) -> int:
        """Multipliers outside the unit circle (by more than :data:`CIRCLE_TOL`)."""
        return count_outside(self.multipliers)

    def spectrum_columns(self) -> dict:
        """The CSV columns of the multipliers' moduli (``mu_abs_1`` ...) and of the test
        functions (``test_<name>``), for the record's ``row``."""
        d = {f"mu_abs_{i}": float(abs(mu)) for i, mu in enumerate(self.multipliers, start=1)}
        d.update({f"test_{k}": float(v) for k, v in self.tests.items()})
        return d


@dataclass(frozen=True)
class BranchPoint(_Multiplied):
    """One periodic orbit on a branch.

    Attributes
    ----------
    index : int
        Position along the branch (0 = the start), located bifurcation points included.
    arclength : float
        Pseudo-arclength from the start, in the continuation's weighted norm
        (:class:`ocp.continuation.arclength.ArclengthOptions.parameter_weight`).
    parameter : float
        The continued parameter's value, in the model's units.
    coordinate : float
        The continuation coordinate: ``parameter`` or, continued in log, ``log(parameter)``.
    x0 : ndarray (n,)
        The orbit's full state at t = 0 (its point on the period map).
    multipliers : ndarray (m,) complex
        Floquet multipliers of the continued states (eigenvalues of their monodromy block), by
        decreasing modulus.
    monodromy : ndarray (m, m)
        That block of the monodromy matrix ``dx(T)/dx(0)``.
    tangent_parameter : float
        ``d coordinate / d s`` of the unit tangent there (changes sign at a fold).
    tests : dict
        Test function values at the point (``ocp.continuation.bifurcations.test_functions``).
    iterations : int
        Newton steps of its corrector (0 for the start).
    residual : float
        ``max |x(T) - x0|`` of the corrector's last evaluation (continued states).
    step : float
        Arclength step that reached it (0 for the start and for located points).
    label : str
        "" for a computed point, else the bifurcation kind of a located point (:data:`KINDS`).
    measures : dict
        What the caller measured of the orbit (e.g. L, PL; ``ocp.continuation.wing``).
    """

    index: int
    arclength: float
    parameter: float
    coordinate: float
    x0: np.ndarray
    multipliers: np.ndarray
    monodromy: np.ndarray
    tangent_parameter: float
    tests: dict = field(default_factory=dict)
    iterations: int = 0
    residual: float = math.nan
    step: float = 0.0
    label: str = ""
    measures: dict = field(default_factory=dict)


    @property
    def stable(self) -> bool:
        """No multiplier outside the unit circle (by more than :data:`CIRCLE_TOL`)."""
        return self.n_unstable == 0

    def row(self, name: str = "value") -> dict:
        """Flat dict of the point: ``name`` (the parameter's value), arclength, moduli ``mu_abs_i``,
        ``test_<name>`` of each test function, its measures."""
        d = {"point": self.index, name: self.parameter, "arclength": self.arclength,
             "max_modulus": self.max_modulus, "n_unstable": self.n_unstable, "stable": self.stable,
             "label": self.label}
        d.update(self.spectrum_columns())
        d.update(tangent_parameter=self.tangent_parameter, residual=self.residual,
                 iterations=self.iterations, step=self.step)
        d.update(self.measures)
        return d


@dataclass(frozen=True)
class SideCheck:
    """A CVODES transient from an orbit on one side of a bifurcation, slightly perturbed.

    Attributes
    ----------
    parameter : float
        The side orbit's parameter value.
    point : int
        Its ``BranchPoint.index``.
    max_modulus : float
        Its largest multiplier modulus.
    predicted : str
        What its multipliers predict over ``periods``: "decays", "grows" or "bounded" (a
        neutral multiplier, on the circle within :data:`CIRCLE_TOL`).
    observed : str
        What the transient did ("decays", "grows", "bounded"), by the distance to the orbit
        over its last periods (:mod:`ocp.continuation.confirm`); "failed" if CVODES failed.
    periods : int
        Periods integrated.
    ratio : float
        Largest distance to the orbit over the last periods / the initial perturbation [-].
    """

    parameter: float
    point: int
    max_modulus: float
    predicted: str
    observed: str
    periods: int
    ratio: float

    @property
    def agrees(self) -> bool:
        return self.predicted == self.observed


@dataclass(frozen=True)
class Confirmation:
    """Transients on both sides of a bifurcation.

    Attributes
    ----------
    before, after : SideCheck or None
        The sides at smaller and larger arclength (None when the branch has no point there).
    stability_change : bool
        The side orbits' multipliers say one is stable and the other not.
    doubled_period : bool or None
        Period doubling only: from the located orbit perturbed along the eigenvector of the
        multiplier -1, ``|x(2T) - x(0)|`` is below a tenth of ``|x(T) - x(0)|`` (the doubled
        period appearing); None for other kinds.
    period_two_ratio : float
        That ratio (NaN for other kinds).
    confirmed : bool or None
        True: both transients did what the multipliers predict, the stability changes across
        the point, and (period doubling) the doubled period appeared; for a branch point, both
        transients did what the multipliers predict and a second branch was found through it
        (``second_branch``), whether or not the stability changes. None: the stability does not
        change across it (e.g. a fold between two unstable orbits) and both transients did what
        the multipliers predict, so there is no change to confirm. False otherwise.
    note : str
        Why not, when not confirmed; for a branch point, where its second branch was found.
    second_branch : bool or None
        Branch point and period doubling only (None for other kinds, or when not looked for):
        Newton from the located orbit along the second direction of the Jacobian's null space
        converged on an orbit other than this branch's at the same parameter
        (``ocp.continuation.bifurcations.switch_branch``; for a period doubling on the map of two
        periods, where that orbit is the doubled one).
    second_branch_value : float
        The parameter's value of that orbit (NaN when none).
    second_branch_separation : float
        Its distance from this branch's orbit at that value, in steps of the switch (NaN when none).
    """

    before: SideCheck | None
    after: SideCheck | None
    stability_change: bool
    doubled_period: bool | None
    period_two_ratio: float
    confirmed: bool | None
    note: str = ""
    second_branch: bool | None = None
    second_branch_value: float = math.nan
    second_branch_separation: float = math.nan


@dataclass(frozen=True)
class Bifurcation:
    """A bifurcation detected between two computed points and located between them.

    Attributes
    ----------
    kind : str
        One of :data:`KINDS`.
    point : BranchPoint
        The located orbit (its ``label`` is ``kind``).
    between : (int, int)
        ``BranchPoint.index`` of the computed points that bracket it.
    critical : complex
        The multiplier nearest the critical value at the located point (+1, -1, or the
        unit-circle pair's member with positive imaginary part).
    outcome : ocp.status.Outcome
        OK when located (the test function's bracket shrank to the tolerance); FAILED with the
        reason otherwise (the point is then the best estimate).
    iterations : int
        Corrector re-solves spent locating it.
    confirmation : Confirmation or None
        None when not confirmed by transients (not asked, or the kind has nothing to confirm).
    doubled : Branch or None
        Period doubling only: the branch of the doubled orbit (period 2T, on
        ``PeriodicOrbitSystem.doubled``) switched to at this point and followed away from it to
        the end of the range; None when not asked for, when no switch found it
        (``confirmation.second_branch`` False) or when the switch's orbit lies outside the range.
    """

    kind: str
    point: BranchPoint
    between: tuple
    critical: complex
    outcome: Outcome
    iterations: int = 0
    confirmation: Confirmation | None = None
    doubled: "Branch | None" = None

    @property
    def parameter(self) -> float:
        return self.point.parameter

    @property
    def confirmed(self) -> bool | None:
        return None if self.confirmation is None else self.confirmation.confirmed

    def row(self, name: str = "value") -> dict:
        """Flat dict: kind, ``name`` (the parameter's value), the critical multiplier, location,
        confirmation (``before_*``, ``after_*``: the side checks), the located orbit's measures."""
        c = self.confirmation
        d = {"kind": self.kind, name: self.parameter, "point": self.point.index,
             "critical_re": float(np.real(self.critical)), "critical_im": float(np.imag(self.critical)),
             "critical_abs": float(abs(self.critical)), "max_modulus": self.point.max_modulus,
             "location_iterations": self.iterations, "located_status": str(self.outcome),
             "confirmed": None if c is None else c.confirmed,
             "stability_change": None if c is None else c.stability_change,
             "doubled_period": None if c is None else c.doubled_period,
             "period_two_ratio": math.nan if c is None else c.period_two_ratio,
             "second_branch": None if c is None else c.second_branch,
             "second_branch_value": math.nan if c is None else c.second_branch_value,
             "second_branch_separation": math.nan if c is None else c.second_branch_separation,
             "note": "" if c is None else c.note}
        for side in ("before", "after"):
            s = getattr(c, side) if c is not None else None
            d.update({f"{side}_value": math.nan if s is None else s.parameter,
                      f"{side}_max_modulus": math.nan if s is None else s.max_modulus,
                      f"{side}_predicted": "" if s is None else s.predicted,
                      f"{side}_observed": "" if s is None else s.observed,
                      f"{side}_ratio": math.nan if s is None else s.ratio,
                      f"{side}_periods": 0 if s is None else s.periods})
        d.update(self.point.measures)
        return d


@dataclass(frozen=True)
class Branch:
    """A branch of periodic orbits in one parameter.

    Attributes
    ----------
    name : str
        The continued parameter's name.
    points : tuple of BranchPoint
        Computed and located points, by arclength.
    bifurcations : tuple of Bifurcation
        By arclength.
    outcome : ocp.status.Outcome
        OK when the branch reached the end of the range; NOT_REACHED when it stopped short
        (the point budget, or it turned back out of the range), FAILED when the corrector
        could not go on at the smallest step (the reason says which).
    rejected : int
        Steps rejected (corrector failed or the tangent turned too far) and retried shorter.
    evaluations : int
        Period integrations with variational equations (corrector steps, location included).
    wall_s : float
        Wall time of the continuation [s].
    """

    name: str
    points: tuple
    bifurcations: tuple
    outcome: Outcome
    rejected: int = 0
    evaluations: int = 0
    wall_s: float = math.nan

    @property
    def parameters(self) -> np.ndarray:
        return np.array([p.parameter for p in self.points])

    def rows(self) -> list[dict]:
        """One dict per point (:meth:`BranchPoint.row`, the parameter under its own name)."""
        return [p.row(self.name) for p in self.points]

    def bifurcation_rows(self) -> list[dict]:
        """One dict per bifurcation (:meth:`Bifurcation.row`)."""
        return [b.row(self.name) for b in self.bifurcations]

    def frame(self):
        """:meth:`rows` as a pandas DataFrame."""
        import pandas as pd  # only here: the records need no pandas
        return pd.DataFrame(self.rows())


# --- two-parameter curves (ocp.continuation.curves) ----------------------------------------
CURVE_KINDS = ("fold", "period_doubling", "torus", "branch_point")
"""Bifurcations followed in two parameters (:mod:`ocp.continuation.curves`); a branch point only
of an orbit symmetric under a half-period shift (continued on the half-period map)."""
SPECIAL_KINDS = ("cusp", "resonance_1_1", "resonance_1_2", "resonance_1_3", "resonance_1_4")
"""Codimension-two points located on a curve: a cusp of a fold curve (the fold's parameter-plane
tangent passes through zero and reverses), the strong resonances of a torus curve (its pair at
the angles 0, pi, 2 pi / 3, pi / 2)."""
ENDING_SPECIALS = ("cusp", "resonance_1_1", "resonance_1_2")
"""Special points at which a curve stops: past them it is no longer the curve of its kind (a
fold curve past a cusp is the other fold; a torus curve past a 1:1 or 1:2 resonance is a neutral
saddle's, its pair real)."""
END_KINDS = ("boundary", "closed") + ENDING_SPECIALS + ("max_points", "failed")
"""How a curve's run ends: it left the parameter box (its last point corrected onto the box's
edge), it came back to its start (a closed curve), a degenerate point, the point budget, or a
corrector failing at the smallest step."""


@dataclass(frozen=True)
class CurvePoint(_Multiplied):
    """One orbit on a curve of bifurcations in two parameters.

    Attributes
    ----------
    index : int
        Position along the curve (0 = one end), located special points included.
    arclength : float
        Pseudo-arclength from the start (negative before it), the curve's weighted norm.
    parameters : (float, float)
        The two parameters' values, in the model's units (``Curve.names``).
    coordinates : (float, float)
        Their continuation coordinates (the value or its log).
    x0 : ndarray (n,)
        The orbit's full state at t = 0.
    multipliers : ndarray (m,) complex
        Floquet multipliers of the continued states, by decreasing modulus.
    monodromy : ndarray (m, m)
        That block of the monodromy over one period.
    critical : complex
        The critical multiplier (nearest +1 for a fold, -1 for a period doubling, the pair's
        member with Im >= 0 for a torus; for a branch point the multiplier of the monodromy
        nearest +1, the half-period map's -1).
    test : float
        The defining test function ``g`` at the point (zero on the curve, to the corrector's
        tolerance; :mod:`ocp.continuation.curves`).
    tests : dict
        The special points' test functions there (``pair_cosine`` on a torus curve, ``cusp`` on
        a fold curve), and ``angle`` (the torus pair's argument [rad]).
    tangent : (float, float)
        ``d coordinate / d s`` of each parameter along the unit tangent.
    n_unstable_other : int
        Multipliers outside the unit circle besides the critical one(s): 0 when the bifurcation
        is a loss of stability of an otherwise stable orbit.
    iterations, residual, step, label, measures
        As :class:`BranchPoint` (``label``: "" for a computed point, else "start", a
        :data:`SPECIAL_KINDS` kind or "boundary").
    """

    index: int
    arclength: float
    parameters: tuple
    coordinates: tuple
    x0: np.ndarray
    multipliers: np.ndarray
    monodromy: np.ndarray
    critical: complex
    test: float
    tests: dict = field(default_factory=dict)
    tangent: tuple = (math.nan, math.nan)
    n_unstable_other: int = 0
    iterations: int = 0
    residual: float = math.nan
    step: float = 0.0
    label: str = ""
    measures: dict = field(default_factory=dict)


    def row(self, names=("p1", "p2")) -> dict:
        """Flat dict: the two parameters under their names, arclength, critical multiplier, test
        functions (``test`` and ``test_<name>``), moduli ``mu_abs_i``, tangent, measures."""
        d = {"point": self.index, names[0]: self.parameters[0], names[1]: self.parameters[1],
             "arclength": self.arclength, "label": self.label, "test": self.test,
             "critical_re": float(np.real(self.critical)), "critical_im": float(np.imag(self.critical)),
             "critical_abs": float(abs(self.critical)), "max_modulus": self.max_modulus,
             "n_unstable": self.n_unstable, "n_unstable_other": self.n_unstable_other}
        d.update(self.spectrum_columns())
        d.update({f"tangent_{names[0]}": self.tangent[0], f"tangent_{names[1]}": self.tangent[1],
                  "residual": self.residual, "iterations": self.iterations, "step": self.step})
        d.update(self.measures)
        return d


@dataclass(frozen=True)
class CurveSpecial:
    """A codimension-two point located on a curve (:data:`SPECIAL_KINDS`).

    Attributes
    ----------
    kind : str
    point : CurvePoint
        The located orbit (its ``label`` is ``kind``).
    outcome : ocp.status.Outcome
        OK when located to the tolerance, FAILED with the reason (the point is the best estimate).
    iterations : int
        Trial orbits spent locating it.
    ends : bool
        Whether the curve stops there (:data:`ENDING_SPECIALS`).
    """

    kind: str
    point: CurvePoint
    outcome: Outcome
    iterations: int = 0
    ends: bool = False


@dataclass(frozen=True)
class CurveEnd:
    """How one run of a curve (from its start, one way) ended.

    Attributes
    ----------
    kind : str
        One of :data:`END_KINDS`.
    outcome : ocp.status.Outcome
        OK for the ends that finish a curve (boundary, closed, a degenerate point), NOT_REACHED
        for the point budget, FAILED for a corrector failing.
    point : int
        ``CurvePoint.index`` of the run's last point.
    """

    kind: str
    outcome: Outcome
    point: int


@dataclass(frozen=True)
class Curve:
    """A curve of bifurcations of one kind in two parameters.

    Attributes
    ----------
    kind : str
        One of :data:`CURVE_KINDS`.
    names : (str, str)
        The parameters: the first is the branch's (where the start was located), the second the
        one added.
    points : tuple of CurvePoint
        From one end to the other (the run towards negative arclength reversed, then the start,
        then the other run).
    specials : tuple of CurveSpecial
        By arclength.
    ends : (CurveEnd, CurveEnd)
        At the first and at the last point (a closed curve's both the same).
    start : int
        ``CurvePoint.index`` of the start.
    outcome : ocp.status.Outcome
        OK when both runs ended at a boundary, a degenerate point or closed the curve.
    rejected, evaluations, wall_s
        As :class:`Branch` (evaluations: every period integration, finite differences included).
    """

    kind: str
    names: tuple
    points: tuple
    specials: tuple
    ends: tuple
    start: int
    outcome: Outcome
    rejected: int = 0
    evaluations: int = 0
    wall_s: float = math.nan

    @property
    def parameters(self) -> np.ndarray:
        """(N, 2) parameter values along the curve."""
        return np.array([p.parameters for p in self.points], dtype=float).reshape(-1, 2)

    @property
    def closed(self) -> bool:
        return self.ends[-1].kind == "closed"

    def rows(self) -> list[dict]:
        return [p.row(self.names) for p in self.points]

    def special_rows(self) -> list[dict]:
        return [{"kind": s.kind, **s.point.row(self.names), "located_status": str(s.outcome),
                 "location_iterations": s.iterations, "ends": s.ends} for s in self.specials]
