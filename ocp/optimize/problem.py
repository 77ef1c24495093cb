"""The stiffness-optimization problem of Section IV, shared by every method that solves it.

Maximize mean power loading PL over the spring stiffnesses, subject to L >= min_lift, the
caller's bounds on the coefficients and the amplitude bounds (``StiffnessOptions.amplitude_bound``,
``Analysis.amplitude_definition``). Category A frees (k_s, k_r) with k_d held at the caller's
``k_d_fixed`` (a stiff value suppresses deviation); category B frees (k_s, k_r, k_d). C_in is a
parameter. The paper's values (Table III bounds, category A's k_d, Table IV's C_in and case
names) are the studies' to pass: see ``studies.paper``.

The collocation optimizer and the GA + Nelder-Mead baseline both take a
:class:`StiffnessProblem` and return an :class:`OptimumResult`, so their rows line up.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from dynamics.equations import PARAM_NAMES

if TYPE_CHECKING:  # the details' field types only: these modules import this one
    from ocp.optimize.solvers import Attempt
    from ocp.periodic.floquet import FloquetResult
    from ocp.periodic.problem import PeriodicResult
    from ocp.simulate.shooting import SimulationResult
    from ocp.verification import Verification

CATEGORIES = ("A", "B")
OPTIMA_COLUMNS = ("case", "C_in", "k_s", "k_r", "k_d", "PL", "L", "stroke_amp_deg", "rotation_amp_deg",
                  "deviation_amp_deg", "stable", "PL_transient", "L_transient", "starts", "solve_s", "status")
"""Columns of ``optima.csv``, in order; results add ``method`` and more after them."""


@dataclass(frozen=True)
class StiffnessProblem:
    """One optimization: category, input torque and bounds.

    No stiffness range or fixed k_d is neutral enough to be a default: the caller gives them
    (the studies pass the paper's, ``studies.paper.problem_args``).

    Attributes
    ----------
    category : {"A", "B"}
    C_in : float
        Input torque coefficient [-].
    bounds : dict
        (min, max) of each stiffness coefficient k_s, k_r, k_d [-], ``0 <= min < max``
        (typically Table III of the paper). Required.
    min_lift : float
        Lower bound on the lift-to-weight ratio L [-] (paper: 1).
    k_d_fixed : float or None
        k_d of category A [-], > 0; required there (None is refused), unused in category B.
    """

    category: str
    C_in: float
    bounds: dict
    min_lift: float = 1.0
    k_d_fixed: float | None = None

    def __post_init__(self):
        if self.category not in CATEGORIES:
            raise ValueError(f"category must be 'A' or 'B', got {self.category!r}")
        if self.category == "A":
            try:
                kd = float(self.k_d_fixed)
            except (TypeError, ValueError):
                kd = math.nan
            if not (math.isfinite(kd) and kd > 0):
                raise ValueError(f"category A holds k_d fixed: give k_d_fixed, a finite number > 0, "
                                 f"got {self.k_d_fixed!r}")
        if not (math.isfinite(self.C_in) and self.C_in > 0):
            # refused, not reported: PL = lift / input power, the objective, is undefined at every point
            raise ValueError(f"C_in must be a finite number > 0: at C_in = 0 the wing is undriven and PL is "
                             f"undefined; got {self.C_in!r}")
        for name in PARAM_NAMES[:3]:
            lo, hi = self.bounds[name]
            if not (0 <= lo < hi):
                raise ValueError(f"bounds[{name!r}] must satisfy 0 <= min < max, got {(lo, hi)}")

    @property
    def free(self) -> tuple[str, ...]:
        """Names of the optimized stiffnesses."""
        return PARAM_NAMES[:2] if self.category == "A" else PARAM_NAMES[:3]

    @property
    def default_case(self) -> str:
        """The row name when the caller gives none: category and C_in, e.g. ``B@C_in=21``."""
        return f"{self.category}@C_in={self.C_in:g}"

    def middle(self) -> dict:
        """The geometric middle of the bounds, ``sqrt(min * max)`` of each free stiffness (the
        arithmetic one where min = 0) [-]: a start that favours no end of a range spanning decades."""
        out = {}
        for n in self.free:
            lo, hi = (float(v) for v in self.bounds[n])
            out[n] = math.sqrt(lo * hi) if lo > 0 else 0.5 * (lo + hi)
        return out

    def full_params(self, values: dict) -> dict:
        """k_s, k_r, k_d, C_in from the free values (k_d fixed in category A)."""
        out = {"k_d": self.k_d_fixed, **{k: float(values[k]) for k in self.free}, "C_in": float(self.C_in)}
        return {k: out[k] for k in PARAM_NAMES}


class _Unset(enum.Enum):
    """The marker of an :class:`OptimumDetails` field never set. An enum member stays itself
    through pickling and copying (a bare ``object()`` would come back as another object, every
    field then read as set)."""

    UNSET = "unset"


_UNSET = _Unset.UNSET


@dataclass
class OptimumDetails:
    """What a method found beyond the :class:`OptimumResult` row, by name: the fields every
    method fills, and the mapping interface of every method's details.

    Each method has its own subclass (:class:`CollocationDetails`, :class:`GANelderMeadDetails`,
    :class:`CMAESDetails`), its fields annotated with their real types. Every field defaults to
    the marker ``_UNSET`` (whatever its annotation): a field never set reads as absent, so
    ``details["x"]`` raises KeyError and ``details.get("x", default)`` gives the default, as
    for a dict. Writing (``details["x"] = v``, ``update``, a mapping given to
    :class:`OptimumResult`) accepts only this class's fields: any other name raises KeyError,
    so a misspelt key, or another method's, fails where it is written (the constructor raises
    TypeError, Python's own). Reading (``[]``, ``get``, ``in``) a field of another method's
    details reads as absent, so code reading results of several methods asks one question of
    all; a name that is no method's field raises KeyError there too. Times in s.

    Attributes
    ----------
    optimize_s, check_s : float
        Time finding the optimum; verifying it (and, for collocation, refining it).
    """

    METHOD: ClassVar[str | None] = None
    """The ``OptimumResult.method`` these details belong to (None: no method's)."""

    optimize_s: float = _UNSET
    check_s: float = _UNSET

    @classmethod
    def names(cls) -> tuple:
        """This class's field names, in order."""
        return tuple(f.name for f in fields(cls))

    def _name(self, key: str, write: bool = False) -> str:
        if key in self.names() or (not write and key in KNOWN_DETAIL_NAMES):
            return key
        why = "another method's field" if key in KNOWN_DETAIL_NAMES else "misspelt?"
        raise KeyError(f"{type(self).__name__} has no field {key!r} ({why}); fields: {', '.join(self.names())}")

    def _value(self, key: str):
        key = self._name(key)
        return getattr(self, key) if key in self.names() else _UNSET  # another method's: not set here

    def __getitem__(self, key: str):
        value = self._value(key)
        if value is _UNSET:
            raise KeyError(key)
        return value

    def __setitem__(self, key: str, value) -> None:
        setattr(self, self._name(key, write=True), value)

    def __contains__(self, key: str) -> bool:
        return self._value(key) is not _UNSET

    def get(self, key: str, default=None):
        value = self._value(key)
        return default if value is _UNSET else value

    def update(self, other=(), **changes) -> None:
        for key, value in {**dict(other), **changes}.items():
            self[key] = value

    def keys(self) -> list:
        return [n for n in self.names() if getattr(self, n) is not _UNSET]

    def reported_orbit(self) -> PeriodicResult | None:
        """The orbit the result reports (:meth:`OptimumResult.confirm_ok` holds it to the model's
        range), or None: none for these details."""
        return None

    def __repr__(self) -> str:
        return f"{type(self).__name__}({', '.join(self.keys())})"


@dataclass(repr=False)
class CollocationDetails(OptimumDetails):
    """The details of the collocation optimizer (:mod:`ocp.optimize.stiffness`): the fields
    of :class:`OptimumDetails` and these.

    Attributes
    ----------
    periodic : PeriodicResult
        The collocation orbit of the winning start.
    attempts : list of Attempt
        Every Ipopt start made for this result.
    objective : {"max_PL", "max_L"}
        Which NLP the reported point optimizes (max_L where L >= min_lift is out of reach).
    lift_active : bool
        L = min_lift within ``lift_active_tol`` at the optimum.
    ipopt_status, iterations, best_start, amplitude_constraints : str, int, str, str
        Of the winning start.
    rejected : list of dict
        Every candidate turned down by the checks: objective, start, L, PL, params, why.
    mesh : str
        The transcription of the reported orbit.
    refined : bool
        The reported orbit is the CVODES-shooting refinement of the collocation one.
    scan_scheme : str
        Integrator of the coarse scan.
    refine_s : float
        Of ``check_s``, the time refining.
    verification : Verification
        The accepted candidate's checks (Floquet multipliers, the transient from rest).
    periodicity_residual : float
        CVODES periodicity residual of the reported orbit [rad, rad/wingbeat].
    floquet : FloquetResult
    transient : SimulationResult
        The check transient from rest at the reported stiffnesses.
    fourier : dict
        Table IV column of the reported wingbeat (``ocp.fourier.fourier_table``).
    collocation : dict
        PL, L, stiffnesses, residual and orbit of the collocation optimum when a refinement
        replaced it.
    refined_periodic : PeriodicResult
        The shooting orbit reported after refinement.
    refine_trust : str
        Which trust region the refinement accepted.
    polished, polish_s : bool, float
        The reported orbit is a polish (``StiffnessOptions.polish_starts``): the best wingbeat
        reached from rest beside a rejected candidate, in ``refined_periodic``; the polishes' time.
    max_L, max_L_result : float, PeriodicResult
        Largest attainable L at this C_in and its orbit (where computed).
    backward_iterations : int
        Ipopt iterations of the backward continuation pass that replaced this result.
    """

    METHOD: ClassVar[str | None] = "collocation"

    periodic: PeriodicResult = _UNSET
    attempts: list[Attempt] = _UNSET
    objective: str = _UNSET
    lift_active: bool = _UNSET
    ipopt_status: str = _UNSET
    iterations: int = _UNSET
    best_start: str = _UNSET
    amplitude_constraints: str = _UNSET
    rejected: list[dict] = _UNSET
    mesh: str = _UNSET
    refined: bool = _UNSET
    scan_scheme: str = _UNSET
    refine_s: float = _UNSET
    verification: Verification = _UNSET
    periodicity_residual: float = _UNSET
    floquet: FloquetResult = _UNSET
    transient: SimulationResult = _UNSET
    fourier: dict = _UNSET
    collocation: dict = _UNSET
    refined_periodic: PeriodicResult = _UNSET
    refine_trust: str = _UNSET
    polished: bool = _UNSET
    polish_s: float = _UNSET
    max_L: float = _UNSET
    max_L_result: PeriodicResult = _UNSET
    backward_iterations: int = _UNSET

    def reported_orbit(self) -> PeriodicResult | None:
        """The shooting refinement's orbit when refined, else the collocation one (None: neither)."""
        return self.get("refined_periodic") if self.get("refined") else self.get("periodic")


@dataclass(repr=False)
class SearchDetails(OptimumDetails):
    """The details a black-box search's result carries (``ocp.optimize.baseline.reported_result``
    and ``verify_reported``, shared by :class:`GANelderMeadDetails` and :class:`CMAESDetails`):
    the fields of :class:`OptimumDetails` and these.

    Attributes
    ----------
    best : dict
        The reported point (stiffnesses, L, PL, ...: ``ocp.optimize.baseline.evaluation_dict``).
    n_failed : int
        Transients evaluated that failed.
    options : dict
        The method's options (``as_dict()``).
    amplitude_bound : float
        The amplitude bound it penalized [rad].
    orbit : dict
        The Floquet verdict of the periodic orbit through the optimum's transient
        (``ocp.optimize.baseline.check_orbit``, its ``result`` moved to ``orbit_result``), or
        ``accepted`` None and why it was not assessed.
    orbit_result : PeriodicResult or None
        That orbit (None where single shooting found none).
    """

    best: dict = _UNSET
    n_failed: int = _UNSET
    options: dict = _UNSET
    amplitude_bound: float = _UNSET
    orbit: dict = _UNSET
    orbit_result: PeriodicResult | None = _UNSET

    def reported_orbit(self) -> PeriodicResult | None:
        return self.get("orbit_result")


@dataclass(repr=False)
class GANelderMeadDetails(SearchDetails):
    """The details of the GA + Nelder-Mead baseline (:mod:`ocp.optimize.baseline`): the fields
    of :class:`SearchDetails` and these.

    Attributes
    ----------
    ga_best : dict
        The GA's best point (stiffnesses, L, PL, ...), where Nelder-Mead started.
    n_ga_evaluations, n_nm_evaluations : int
        Transients evaluated by each phase.
    nm_message : str
        Why Nelder-Mead stopped (scipy's message).
    nm_iterations : int
    """

    METHOD: ClassVar[str | None] = "ga-nm"

    ga_best: dict = _UNSET
    n_ga_evaluations: int = _UNSET
    n_nm_evaluations: int = _UNSET
    nm_message: str = _UNSET
    nm_iterations: int = _UNSET


@dataclass(repr=False)
class CMAESDetails(SearchDetails):
    """The details of the CMA-ES search (:mod:`ocp.optimize.cmaes`): the fields of
    :class:`SearchDetails`, none of its own (its restarts are told in the result's message)."""

    METHOD: ClassVar[str | None] = "cma-es"


METHOD_DETAILS = (CollocationDetails, GANelderMeadDetails, CMAESDetails)
"""The details class of each method (its ``METHOD``, an ``OptimumResult.method``)."""


def details_class(method: str) -> type[OptimumDetails]:
    """The details class of ``method`` (``OptimumDetails`` itself for a method of none)."""
    return next((c for c in METHOD_DETAILS if c.METHOD == method), OptimumDetails)


KNOWN_DETAIL_NAMES = frozenset(n for c in (OptimumDetails, *METHOD_DETAILS) for n in c.names())
"""Every field name of any method's details: reading one another method has is no misspelling."""


@dataclass
class OptimumResult:
    """An optimum (or a failed attempt) of a :class:`StiffnessProblem`.

    ``status`` is "ok" only when the method converged to a point satisfying the constraints,
    every number it reports is finite and its orbit stays inside the model's range
    (:meth:`confirm_ok`); anything else says what went wrong and the numbers must not be used
    as an optimum. Angles in degrees, PL in s/m.

    ``extra`` is the method's details (``details_class(method)``, e.g. :class:`CollocationDetails`;
    empty by default). A mapping given instead (to the constructor, ``dataclasses.replace``
    or ``res.extra = {...}``) becomes the details class of the one it replaces, else of
    ``method``, a name that is not its field raising KeyError; details of another method's class
    raise TypeError.
    """

    case: str
    category: str
    C_in: float
    method: str
    status: str
    k_s: float = math.nan
    k_r: float = math.nan
    k_d: float = math.nan
    PL: float = math.nan
    L: float = math.nan
    stroke_amp_deg: float = math.nan
    rotation_amp_deg: float = math.nan
    deviation_amp_deg: float = math.nan
    stable: bool | None = None
    max_floquet_modulus: float = math.nan
    PL_transient: float = math.nan
    L_transient: float = math.nan
    starts: str = ""
    solve_s: float = math.nan
    n_evaluations: int = 0
    message: str = ""
    history: list = field(default_factory=list, repr=False)
    extra: OptimumDetails = field(default_factory=dict, repr=False)

    def __setattr__(self, name, value):
        if name == "extra":
            kind = details_class(self.method)
            if not isinstance(value, OptimumDetails):  # a mapping: this method's details
                value = as_details(value, kind)
            elif not isinstance(value, kind):
                raise TypeError(f"a {self.method!r} result holds {kind.__name__}, not {type(value).__name__}")
        object.__setattr__(self, name, value)

    @property
    def success(self) -> bool:
        return self.status == "ok"

    def reported_numbers(self) -> dict:
        """The numbers this result gives as its answer, by name (what "ok" requires finite).

        The stiffnesses, PL, L and amplitudes always; the multipliers' ``max_floquet_modulus``
        once the orbit was assessed (``stable`` set); ``PL_transient`` and ``L_transient`` once
        a check transient ran (``extra["transient"]``; the GA + Nelder-Mead's are PL and L).
        """
        names = ["k_s", "k_r", "k_d", "PL", "L", "stroke_amp_deg", "rotation_amp_deg", "deviation_amp_deg"]
        if self.stable is not None:
            names.append("max_floquet_modulus")
        if self.extra.get("transient") is not None:
            names += ["PL_transient", "L_transient"]
        return {n: getattr(self, n) for n in names}

    def confirm_ok(self) -> "OptimumResult":
        """Hold an "ok" to its numbers: it becomes "failed: ..." when one of
        :meth:`reported_numbers` is not finite or the reported orbit (the shooting refinement's
        when refined, else the method's) leaves ``ocp.simulate.shooting.MOTION_RANGE``. Any
        other status is left as it is. Call it whenever the status or numbers are (re)set to
        an answer; returns ``self``."""
        from ocp.simulate.shooting import motion_outcome, outside_range
        from ocp.status import finite_outcome

        if not self.success:
            return self
        outcome = finite_outcome(self.reported_numbers())
        orbit = self.extra.reported_orbit()
        t, x = getattr(orbit, "t", None), getattr(orbit, "x", None)
        if outcome.ok and t is not None and x is not None and np.size(x):  # a number not finite is named first
            outcome = motion_outcome(outside_range(np.asarray(t), np.asarray(x)), {},
                                     what="the orbit left the model's range")
        self.status = str(outcome)
        return self

    def row(self) -> dict:
        """The ``optima.csv`` row: OPTIMA_COLUMNS first, then method, evaluations, message."""
        row = {k: getattr(self, k) for k in OPTIMA_COLUMNS}
        row.update(method=self.method, max_floquet_modulus=self.max_floquet_modulus,
                   n_evaluations=self.n_evaluations, message=self.message)
        return row


def as_details(values, kind: type[OptimumDetails] = OptimumDetails) -> OptimumDetails:
    """A ``kind`` (an :class:`OptimumDetails` class) from a mapping of its field names (a name
    that is not a field of ``kind`` raises KeyError)."""
    d = kind()
    d.update(values or {})
    return d


def driven_c_in(value, name: str) -> float:
    """``value`` as a float, refused unless a finite number > 0 (``name``: the argument, for the message).

    An optimization maximizes the power loading of a driven wing: at C_in = 0 the input power
    is 0 and PL = L / P is not a number. (C_in = 0 stays
    valid for a simulation, ``ocp.simulate.shooting``: an undriven or prescribed wing.)
    """
    try:
        c = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: C_in must be a number > 0, got {value!r}") from None
    if not (math.isfinite(c) and c > 0):
        raise ValueError(f"{name}: C_in must be a finite number > 0 (the optimizer maximizes the power loading of "
                         f"a driven wing), got {value!r}")
    return c
