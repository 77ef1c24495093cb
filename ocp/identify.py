"""Identification: which coefficients (and model quantities) give an observed wingbeat?

The inverse of every other study: given one or more **targets** (measured features of a
wingbeat, each with a standard deviation) find the spring stiffnesses, drive and shared
model quantities whose periodic orbits match them best, in ONE Ipopt NLP that holds one
collocated periodic orbit per target and minimizes

    chi^2 = sum over targets and features of ((model feature - measured) / sigma)^2

(phase features by their wrapped difference). API::

    from ocp.identify import Target, Identifier
    t = Target.from_features("R3", {"L": (1.56, 0.05), "stroke_amp_deg": (72.2, 2.0)},
                             coefficients={"k_s": 33.92, "k_r": 8, "k_d": 1410, "C_in": 21})
    ident = Identifier([t], free=("k_r", "k_d"))        # the NLP is built once
    fit = ident.fit()                                    # IdentifyResult
    fit.values, fit.residuals, fit.orbits[0].verdict
    idf = ident.identifiability(fit)                     # singular values, linearized CIs
    prof = ident.profile(fit, "k_r", n=7)                # refits with k_r fixed on a grid

Free quantities. ``free`` names coefficients among k_s, k_r, k_d, C_in that are fitted for
every target separately (``"k_r[R3]"`` in the results); ``share`` names quantities fitted
once for all targets: a coefficient (one value for every target), or a model quantity of
:data:`SHARED_QUANTITIES`: ``drive_scale`` (multiplies every target's C_in), ``rho_air``
[kg/m^3], ``C_rd`` [-], ``C_rot`` [-] (``pi (3/4 - x0_hat)``: only under
``Conventions.rotational_coefficient = "thin_airfoil"``, the reading ``paper-pitch``), ``I_yy`` [kg m^2] and ``m_body``
[kg] (the weight L is referred to). The aerodynamic and inertial ones become symbols of the
model (``dynamics.build_model(symbolic=...)``); ``drive_scale`` and ``m_body`` act in the NLP
(on C_in, on L).

Features (:data:`FEATURES`), computed inside the NLP from the collocation points:

- ``L``, ``PL``: from the lifted cycle means, as :mod:`ocp.periodic.problem`.
- ``stroke_amp_deg``, ``rotation_amp_deg``, ``deviation_amp_deg``: half peak-to-peak;
  ``deviation_max_deg``, ``deviation_min_deg``: extremes of theta. Each extreme is the vertex
  of the parabola through the extreme collocation point and its two neighbours; which point is
  the extreme is an NLP parameter, updated after each solve until it no longer changes
  (``IdentifyOptions.selection_passes``). A lifted max/min variable would not do: a least-
  squares objective would lift it above the orbit's real maximum to meet a larger target.
- ``A_phi1_deg``, ``A_psi1_deg``: first-harmonic amplitudes; ``gamma_phi_deg`` (stroke phase),
  ``delta_psi_deg`` (rotation minus stroke), ``delta_theta_deg`` (deviation's second harmonic,
  the figure-of-eight's base one, minus the stroke's, ``Analysis.deviation_phase``): in
  ``Analysis.fourier_basis``, as :func:`ocp.fourier.fourier_table`, by the collocation
  quadrature of the Fourier integrals. A phase residual is the wrapped angle between the
  model's phasor and the target's, so it has no jump at +-180 deg.

Every fitted orbit is then checked like the project's optima (:func:`ocp.verification.judge`):
re-solved by CVODES single shooting at the fitted values (periodicity residual), its Floquet
multipliers (margin 0.02) and a 40-wingbeat transient from rest (L, PL within 1 %). The
features are measured again on that orbit (grid extremes, :func:`ocp.fourier.fourier_table`).

Identifiability (:meth:`Identifier.identifiability`): the Jacobian of the weighted residuals
with respect to the free quantities at the fit, by the implicit function theorem on the
collocation equations (exact for the discrete orbit; tested against finite differences of
re-solved orbits), its singular values (relative to log-changes of the quantities), the
linearized standard deviations ``sqrt(diag((J^T J)^-1))``; and profiles
(:meth:`Identifier.profile`): chi^2 refitted with one quantity fixed on a grid, whose
``Delta chi^2 = 3.84`` crossings give a 95 % confidence interval (sigmas must be standard
deviations for that reading).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np
from scipy import sparse
from scipy.sparse import linalg as splinalg

from dynamics import Conventions, Model, Morphology, build_model
from dynamics.conventions import THIN_AIRFOIL
from dynamics.equations import PARAM_NAMES

from ocp.analysis import Analysis, coerce
from ocp.interrupt import reraise_interrupt
from ocp.threads import one_thread
from ocp.periodic.collocation import Collocation
from ocp.fourier import fourier_table, wrap_deg
from ocp.packing import NamedVector
from ocp.periodic.problem import POWER_VELOCITY, PeriodicResult, refine_by_shooting, shooting_solver
from ocp.simulate.shooting import ShootingOptions, Simulator
from ocp.verification import VerificationOptions

FEATURES = {
    "L": ("-", "lift-to-weight ratio (Analysis.lift_wings wings)"),
    "PL": ("s/m", "power loading, mean lift / mean input power"),
    "stroke_amp_deg": ("deg", "stroke amplitude, half peak-to-peak of phi"),
    "rotation_amp_deg": ("deg", "rotation amplitude, half peak-to-peak of psi"),
    "deviation_amp_deg": ("deg", "deviation amplitude, half peak-to-peak of theta"),
    "deviation_max_deg": ("deg", "largest deviation theta"),
    "deviation_min_deg": ("deg", "smallest deviation theta"),
    "A_phi1_deg": ("deg", "first-harmonic amplitude of the stroke"),
    "A_psi1_deg": ("deg", "first-harmonic amplitude of the rotation"),
    "gamma_phi_deg": ("deg", "first-harmonic phase of the stroke (Analysis.fourier_basis)"),
    "delta_psi_deg": ("deg", "rotation minus stroke first-harmonic phase"),
    "delta_theta_deg": ("deg", "deviation (2nd harmonic) minus stroke phase (Analysis.deviation_phase)"),
}
"""Feature name -> (unit, meaning)."""
PHASE_FEATURES = ("gamma_phi_deg", "delta_psi_deg", "delta_theta_deg")
SHARED_QUANTITIES = {
    "drive_scale": ("-", "factor on every target's C_in", 1.0, (0.05, 20.0)),
    "rho_air": ("kg/m^3", "air density", None, (0.05, 20.0)),
    "C_rd": ("-", "rotational damping coefficient", None, (0.0, 100.0)),
    "C_rot": ("-", "rotational force coefficient pi (3/4 - x0_hat)", None, (-5.0, 10.0)),
    "I_yy": ("kg m^2", "wing moment of inertia about the span axis (pitch)", None, None),
    "m_body": ("kg", "insect body mass: only the weight L is referred to (the wing's motion does not depend on it)",
               None, None),
}
"""Model quantity -> (unit, meaning, nominal (None: the morphology's), bounds (None: 0.05-20 x nominal))."""
COEFFICIENT_BOUNDS = {"k_s": (1.0, 500.0), "k_r": (0.1, 300.0), "k_d": (1.0, 1e5), "C_in": (0.5, 300.0)}
"""Default bounds of the four coefficients when fitted [-]."""
_SCALE = {"k_s": 10.0, "k_r": 1.0, "k_d": 1000.0, "C_in": 10.0, "drive_scale": 1.0, "rho_air": 1.0,
          "C_rd": 1.0, "C_rot": 1.0}
_SCALED_BY_NOMINAL = ("I_yy", "m_body")
_SYMBOL = {"rho_air": "rho_air", "C_rd": "C_rd", "C_rot": "x0_hat", "I_yy": "I_yy"}
_ANGLE_ROW = {"phi": 0, "theta": 1, "psi": 2}
CHI2_95 = 3.841458820694124
"""Delta chi^2 of a 95 % interval for one parameter (chi-square, 1 degree of freedom)."""
_EPS = 1e-12


@dataclass(frozen=True)
class Feature:
    """One measured feature of a target.

    Attributes
    ----------
    name : str
        A key of :data:`FEATURES`.
    value : float
        The measurement, in the feature's unit (:data:`FEATURES`).
    sigma : float
        Its standard deviation (> 0), same unit; the residual is divided by it.
    """

    name: str
    value: float
    sigma: float

    def __post_init__(self):
        if self.name not in FEATURES:
            raise ValueError(f"unknown feature {self.name!r}; known: {', '.join(FEATURES)}")
        if not math.isfinite(float(self.value)):
            raise ValueError(f"feature {self.name}: value must be a finite number, got {self.value!r}")
        if not (math.isfinite(float(self.sigma)) and float(self.sigma) > 0):
            raise ValueError(f"feature {self.name}: sigma must be a positive number, got {self.sigma!r}")


@dataclass(frozen=True)
class Target:
    """A wingbeat to match: its features and its known (or starting) coefficients.

    Attributes
    ----------
    name : str
    features : tuple of Feature
    coefficients : dict
        k_s, k_r, k_d, C_in [-], all four: the fixed values of the coefficients that are not
        fitted, the starting values of those that are. No wingbeat is neutral enough to be a
        default (``studies.identify`` fills Table II's R3 into a target file's missing rows).
    """

    name: str
    features: tuple
    coefficients: dict = field(default_factory=dict)

    def __post_init__(self):
        if not self.name or any(c in self.name for c in "[],"):
            raise ValueError(f"target name must be non-empty without '[', ']' or ',', got {self.name!r}")
        names = [f.name for f in self.features]
        if not names:
            raise ValueError(f"target {self.name} has no features")
        if len(set(names)) != len(names):
            raise ValueError(f"target {self.name} gives a feature twice: {names}")
        bad = [c for c in self.coefficients if c not in PARAM_NAMES]
        if bad:
            raise ValueError(f"target {self.name}: unknown coefficient(s) {bad}; known: {', '.join(PARAM_NAMES)}")
        missing = [c for c in PARAM_NAMES if c not in self.coefficients]
        if missing:
            raise ValueError(f"target {self.name}: give every coefficient {', '.join(PARAM_NAMES)} (the fixed value, "
                             f"or the start value of a fitted one); missing: {', '.join(missing)}")
        for c, v in self.coefficients.items():
            if not (math.isfinite(float(v)) and float(v) >= 0):
                raise ValueError(f"target {self.name}: {c} must be a finite number >= 0, got {v!r}")

    @classmethod
    def from_features(cls, name: str, features: dict, coefficients: dict | None = None) -> "Target":
        """From ``{feature: (value, sigma)}``."""
        return cls(name, tuple(Feature(k, float(v), float(s)) for k, (v, s) in features.items()),
                   dict(coefficients or {}))

    def coefficient(self, name: str) -> float:
        return float(self.coefficients[name])

    def feature(self, name: str) -> Feature | None:
        return next((f for f in self.features if f.name == name), None)

    def with_values(self, values: dict) -> "Target":
        """The same target with other measured values (e.g. noise added), same sigmas."""
        return replace(self, features=tuple(Feature(f.name, float(values.get(f.name, f.value)), f.sigma)
                                            for f in self.features))


@dataclass(frozen=True)
class IdentifyOptions:
    """Settings of the identification NLP and its checks.

    Attributes
    ----------
    collocation : Collocation
        Transcription of every orbit (Radau, event-aligned; default 16 x 4). Its first-order
        error is removed from the fitted features by the defect corrections (``corrections``),
        so the mesh sets the NLP's speed more than the fit's accuracy (the synthetic recovery
        test meets 1 % with the quick study's 12 x 4).
    tol : float
        Ipopt tolerance.
    max_iter : int
    selection_passes : int
        Solves allowed for the extreme points of the amplitude features to settle.
    bounds : dict
        Bounds of fitted quantities, ``name -> (lo, hi)`` in their units (overrides
        :data:`COEFFICIENT_BOUNDS` and :data:`SHARED_QUANTITIES`).
    verification : ocp.verification.VerificationOptions
        The checks of every fitted orbit (:func:`ocp.verification.judge`): |mu| <= 1 -
        ``stability_margin``; the transient from rest (``transient``, default ``ShootingOptions()``:
        40 wingbeats, the last 10 averaged; measured by ``analysis``) within ``transient_rtol`` in
        L and PL; an orbit whose CVODES periodicity residual exceeds ``refine_tol`` [rad, rad/wb]
        is rejected.
    corrections : int
        Defect corrections of the discretization error: collocation converges only at first
        order on these orbits (the lift jumps), so a 20 x 4 orbit's features differ from the
        exact (shooting) orbit's by ~0.05-1 %. After a checked fit, each target value is
        shifted by (collocation feature - shooting feature) at the fit and the fit repeated,
        up to this many times, so that the EXACT orbit's features are the ones fitted; the
        reported residuals are always those of the checked (shooting) orbit. 0: none.
    nlp_cache : str, optional
        Folder of built solvers (``ocp.cache.NLPCache``; "" the default folder, None: build).
    print_level : int
        Ipopt print level.
    analysis : ocp.analysis.Analysis
        How the features are measured (L's wings, the Fourier basis and phase reference);
        the check transient (``verification.transient``) is given the same.
    """

    collocation: Collocation = Collocation(n_intervals=16, degree=4)
    tol: float = 1e-8
    max_iter: int = 500
    selection_passes: int = 6
    bounds: dict = field(default_factory=dict)
    verification: VerificationOptions = field(default_factory=VerificationOptions)
    corrections: int = 2
    nlp_cache: str | None = None
    print_level: int = 0
    analysis: Analysis = field(default_factory=Analysis)

    def __post_init__(self):
        object.__setattr__(self, "analysis", coerce(self.analysis, "IdentifyOptions"))
        if not isinstance(self.verification, VerificationOptions):
            raise ValueError("IdentifyOptions.verification must be an ocp.verification.VerificationOptions")
        # the check transient measures what the fit measures
        object.__setattr__(self, "verification", self.verification.measured_by(self.analysis, ShootingOptions()))
        if self.collocation.scheme != "radau" or not self.collocation.events:
            raise ValueError("IdentifyOptions.collocation must be an event-aligned Radau collocation "
                             "(the feature quadratures use its end-point nodes)")
        if not (self.tol > 0 and self.max_iter >= 1 and self.selection_passes >= 1):
            raise ValueError("IdentifyOptions: tol > 0, max_iter >= 1 and selection_passes >= 1 are required")


@dataclass
class OrbitCheck:
    """The checks of one fitted orbit.

    Attributes
    ----------
    target : str
    coefficients : dict
        k_s, k_r, k_d and the effective C_in (drive_scale applied) the orbit has [-].
    verdict : str
        "accepted" or "rejected: why" (:func:`ocp.verification.judge`).
    stable : bool or None
    max_floquet_modulus : float
    periodicity_residual : float
        CVODES residual of the reported orbit [rad, rad/wb].
    refine_note : str
    L, PL : float
        Of the reported orbit.
    L_transient, PL_transient : float
        Of the transient from rest.
    transient_status : str
    features : dict
        Every feature of :data:`FEATURES` measured on the reported orbit (grid extremes,
        ``fourier_table``).
    t, x : ndarray
        The reported orbit on a uniform grid over one wingbeat.
    x0, t0 : ndarray, float
        Its start state and time (where the checks integrate from).
    """

    target: str
    coefficients: dict
    verdict: str
    stable: bool | None
    max_floquet_modulus: float
    periodicity_residual: float
    refine_note: str
    L: float
    PL: float
    L_transient: float
    PL_transient: float
    transient_status: str
    features: dict
    t: np.ndarray
    x: np.ndarray
    x0: np.ndarray = field(default_factory=lambda: np.zeros(6))
    t0: float = 0.0

    @property
    def accepted(self) -> bool:
        return self.verdict == "accepted"


@dataclass
class IdentifyResult:
    """A fit. Check ``success`` and each orbit's ``verdict`` before using the numbers.

    Attributes
    ----------
    status : str
        Ipopt's return status of the last solve.
    success : bool
    values : dict
        Fitted quantity -> value in its unit (``"k_r[R3]"`` for per-target coefficients).
    fixed : dict
        Quantities held fixed in this solve (profiles), name -> value.
    chi2 : float
        The NLP objective at the fit (collocation features, against the corrected targets).
    chi2_checked : float
        chi^2 of the checked (shooting) orbits' features against the given targets: the
        number to judge the fit by.
    offsets : dict
        ``(target, feature) -> collocation minus shooting feature`` the targets were shifted
        by (``IdentifyOptions.corrections``).
    corrections : int
        Defect corrections made.
    targets : tuple of Target
        The targets fitted (as given, before any shift).
    residuals : list of dict
        One row per target feature: target, feature, unit, target value, sigma, the NLP's
        fitted value, the weighted residual, and the value measured on the checked orbit.
    nlp_features : dict
        target -> every feature of the NLP orbit.
    orbits : list of OrbitCheck
        Empty when not checked.
    iterations : int
        Ipopt iterations over all passes.
    passes : int
        Solves until the extreme points settled.
    solve_s, check_s : float
        Wall time of the solves and of the checks [s].
    w : ndarray
        The decision vector (warm starts).
    """

    status: str
    success: bool
    values: dict
    fixed: dict
    chi2: float
    residuals: list
    nlp_features: dict
    orbits: list = field(default_factory=list)
    iterations: int = 0
    passes: int = 0
    solve_s: float = math.nan
    check_s: float = 0.0
    w: np.ndarray = field(default_factory=lambda: np.zeros(0))
    par: np.ndarray = field(default_factory=lambda: np.zeros(0))
    start: str = ""
    offsets: dict = field(default_factory=dict)
    chi2_checked: float = math.nan
    corrections: int = 0
    targets: tuple = ()

    @property
    def all_accepted(self) -> bool:
        return bool(self.orbits) and all(o.accepted for o in self.orbits)

    @property
    def fit_quality(self) -> tuple[float, str]:
        """``(p, verdict)`` of ``chi2_checked`` against its degrees of freedom (:func:`fit_quality`).

        Ipopt's success says the fit is a local minimum, not that the model matches the features:
        read this before trusting the values."""
        return fit_quality(self.chi2_checked, len(self.residuals), len(self.values))


def fit_quality(chi2: float, n_features: int, n_free: int, level: float = 0.01) -> tuple[float, str]:
    """How well a fit matches its features: the chi-square tail probability and a verdict.

    Parameters
    ----------
    chi2 : float
        chi^2 of the checked orbits' features (sigmas are standard deviations).
    n_features, n_free : int
        Features fitted, and quantities fitted: ``n_features - n_free`` degrees of freedom.
    level : float
        Tail probability below which the fit is called poor (default 1 %).

    Returns
    -------
    p : float
        ``P(chi^2_dof >= chi2)`` (scipy's chi-square survival function); with no degree of freedom
        (as many features as quantities) 1 when chi^2 <= :data:`CHI2_95`, else 0; nan when chi^2 is not finite.
    verdict : str
        "consistent (...)" or "poor fit: ... (a local minimum, or a model that cannot match these
        features: try other starts, --multistart)", with the numbers.
    """
    from scipy.stats import chi2 as chi2_dist

    dof = int(n_features) - int(n_free)
    if not math.isfinite(chi2):
        return math.nan, "not assessed: chi^2 is not finite"
    if dof < 0:
        return math.nan, f"not assessed: {n_free} quantities fitted to {n_features} features"
    p = float(chi2_dist.sf(chi2, dof)) if dof > 0 else float(chi2 <= CHI2_95)
    what = f"chi^2 = {chi2:.3g} for {dof} degree(s) of freedom" + (f" (p = {p:.2g})" if dof > 0 else "")
    if p >= level:
        return p, f"consistent: {what}"
    return p, (f"poor fit: {what}: a local minimum, or a model that cannot match these features "
               "(try other starts: --multistart)")


@dataclass
class Identifiability:
    """What the data pin down at a fit (linearized).

    Attributes
    ----------
    names : tuple of str
        The free quantities, in the Jacobian's column order.
    jacobian : ndarray (n_residuals, n_free)
        d(weighted residual)/d(quantity) [1/unit].
    singular_values : ndarray
        Of the Jacobian with respect to relative changes, ``J diag(values)`` (unit-free).
    right_vectors : ndarray
        Right singular vectors (columns), same order.
    std : dict
        Linearized standard deviation of each quantity, ``sqrt(diag((J^T J)^-1))`` [unit]
        (inf when J^T J is singular).
    condition : float
        Largest over smallest singular value.
    rank : int
        Singular values above ``1e-8`` times the largest.
    """

    names: tuple
    jacobian: np.ndarray
    singular_values: np.ndarray
    right_vectors: np.ndarray
    std: dict
    condition: float
    rank: int


@dataclass
class Profile:
    """chi^2 refitted with one quantity fixed on a grid.

    Attributes
    ----------
    name : str
    grid : ndarray
        The fixed values [unit].
    chi2 : ndarray
        Best chi^2 at each (nan where the refit failed).
    status : list of str
    best : float
        chi^2 of the fit.
    ci : (float, float)
        Where chi^2 - best crosses :data:`CHI2_95` on each side (linear interpolation), nan
        when it does not within the grid.
    verdict : str
        "identifiable: 95 % CI [lo, hi]", or which side is not bounded within the grid.
    others : list of dict
        The other free quantities' values at each grid point.
    """

    name: str
    grid: np.ndarray
    chi2: np.ndarray
    status: list
    best: float
    ci: tuple
    verdict: str
    others: list


def quantity_unit(name: str) -> str:
    """Unit of a fitted quantity (``"k_r[R3]"``, ``"rho_air"``, ...)."""
    base = name.split("[")[0]
    if base in PARAM_NAMES:
        return "-"
    return SHARED_QUANTITIES[base][0]


class Identifier:
    """The identification NLP for a set of targets, built once.

    Parameters
    ----------
    targets : sequence of Target
        Their feature values and sigmas are NLP parameters: :meth:`fit` accepts other
        targets with the same names and features (e.g. noise added) without a rebuild.
    free : sequence of str
        Coefficients fitted per target (among k_s, k_r, k_d, C_in).
    share : sequence of str
        Quantities fitted once for all targets: coefficients, or :data:`SHARED_QUANTITIES`.
    conventions : Conventions, optional
    morphology : Morphology, optional
        Nominal values of the shared model quantities (default Table I).
    options : IdentifyOptions, optional
    start : dict, optional
        Start values of the shared quantities (default nominal; coefficients: the first
        target's).
    """

    def __init__(self, targets, free=(), share=(), conventions: Conventions | None = None,
                 morphology: Morphology | None = None, options: IdentifyOptions | None = None,
                 start: dict | None = None):
        tic = time.perf_counter()
        self.targets = tuple(targets)
        if not self.targets:
            raise ValueError("give at least one target")
        names = [t.name for t in self.targets]
        if len(set(names)) != len(names):
            raise ValueError(f"target names must be distinct, got {names}")
        self.free, self.share = tuple(free), tuple(share)
        for n in self.free:
            if n not in PARAM_NAMES:
                raise ValueError(f"--free names coefficients fitted per target among {', '.join(PARAM_NAMES)}; "
                                 f"got {n!r} (shared model quantities go to --share)")
        for n in self.share:
            if n not in PARAM_NAMES and n not in SHARED_QUANTITIES:
                raise ValueError(f"unknown shared quantity {n!r}; known: {', '.join(PARAM_NAMES + tuple(SHARED_QUANTITIES))}")
        both = set(self.free) & set(self.share)
        if both or len(set(self.free)) != len(self.free) or len(set(self.share)) != len(self.share):
            raise ValueError(f"a quantity is named twice or both free and shared: free {self.free}, share {self.share}")
        if not self.free and not self.share:
            raise ValueError("nothing to fit: give --free and/or --share quantities")
        self.conventions = conventions or Conventions()
        if "C_rot" in self.share and self.conventions.rotational_coefficient != THIN_AIRFOIL:
            # C_rot is fitted through the pitch axis of pi (3/4 - x0_hat); a fixed constant ignores it
            raise ValueError(f"--share C_rot fits the thin-airfoil coefficient pi (3/4 - x0_hat), but the model's "
                             f"rotational_coefficient is the constant {self.conventions.rotational_coefficient!r}: "
                             "use --reading paper-pitch (or --set rotational_coefficient=thin_airfoil), or do not "
                             "share C_rot")
        self.morphology = morphology or Morphology.fruit_fly()
        self.options = options or IdentifyOptions()
        self.symbolic = tuple(_SYMBOL[n] for n in self.share if n in _SYMBOL)
        self.model: Model = build_model(self.conventions, self.morphology, symbolic=self.symbolic)
        self.nominal = self._nominal()
        self.theta_names = tuple(self.share) + tuple(f"{c}[{t.name}]" for t in self.targets for c in self.free)
        self.start_values = dict(start or {})
        self._build()
        self.build_s = time.perf_counter() - tic
        self._models: dict = {}
        self._helpers: dict = {}

    # --- quantities -----------------------------------------------------------------------
    def _nominal(self) -> dict:
        m = self.morphology
        return {"drive_scale": 1.0, "rho_air": m.rho_air, "C_rd": m.C_rd,
                "C_rot": math.pi * (0.75 - m.x0_hat), "I_yy": m.I_yy, "m_body": m.m_body}

    def scale(self, name: str) -> float:
        base = name.split("[")[0]
        if base in _SCALED_BY_NOMINAL:
            return self.nominal[base]
        return _SCALE[base]

    def bounds(self, name: str) -> tuple:
        base = name.split("[")[0]
        if base in self.options.bounds:
            lo, hi = self.options.bounds[base]
        elif base in COEFFICIENT_BOUNDS:
            lo, hi = COEFFICIENT_BOUNDS[base]
        else:
            b = SHARED_QUANTITIES[base][3]
            nom = self.nominal[base]
            lo, hi = b if b is not None else (0.05 * nom, 20 * nom)
        if base == "I_yy":  # the inertia tensor must stay positive definite
            lo = max(lo, 1.001 * self.morphology.I_yz ** 2 / self.morphology.I_zz)
        return float(lo), float(hi)

    def start_value(self, name: str) -> float:
        if name in self.start_values:
            return float(self.start_values[name])
        base, _, tgt = name.partition("[")
        if tgt:
            target = next(t for t in self.targets if t.name == tgt[:-1])
            return target.coefficient(base)
        if base in PARAM_NAMES:
            return self.targets[0].coefficient(base)
        return float(self.nominal[base])

    # --- the NLP --------------------------------------------------------------------------
    def _build(self):
        coll = self.options.collocation
        morph, an = self.morphology, self.options.analysis
        N, d = coll.n_intervals, coll.degree
        C, D, B = coll.coefficients()
        tau = coll.tau
        self.M = N * d
        theta = NamedVector("theta")
        for n in self.theta_names:
            theta.add(n)
        blocks = []
        for t in self.targets:
            wj = NamedVector(f"w_{t.name}")
            coll.declare(wj, 6)
            wj.add("mean_lift")
            wj.add("mean_power")
            blocks.append(wj)
        par = NamedVector("par")
        for t in self.targets:
            for c in PARAM_NAMES:
                par.add(f"{c}[{t.name}]")
            for f in FEATURES:
                par.add(f"value:{f}[{t.name}]")
                par.add(f"weight:{f}[{t.name}]")
            for a in _ANGLE_ROW:
                par.add(f"sel_max_{a}[{t.name}]", self.M)
                par.add(f"sel_min_{a}[{t.name}]", self.M)
        TH = theta.symbols(ca.SX)
        P = par.symbols(ca.SX)
        phys = {n: self.scale(n) * TH[n] for n in self.theta_names}
        cons, residuals, feats_all, means_all, pts_all = [], [], [], [], []
        self.feature_slices = {}
        lift_scale, power_scale = morph.weight, morph.weight * POWER_VELOCITY
        extras = []
        for n in self.share:
            if n in _SYMBOL:
                v = phys[n]
                extras.append(0.75 - v / math.pi if n == "C_rot" else v)
        drive = phys.get("drive_scale", 1.0)
        self.discs = []
        self.residual_index = []
        for t, wj in zip(self.targets, blocks):
            W = wj.symbols(ca.SX)
            coef = {}
            for c in PARAM_NAMES:
                if c in self.share:
                    coef[c] = phys[c]
                elif c in self.free:
                    coef[c] = phys[f"{c}[{t.name}]"]
                else:
                    coef[c] = P[f"{c}[{t.name}]"]
            c_in = coef["C_in"] * drive
            p = ca.vertcat(coef["k_s"], coef["k_r"], coef["k_d"], c_in, *extras)
            disc = coll.discretize(self.model, W, p)
            self.discs.append(disc)
            for name, expr, lb, ub in disc.constraints:
                cons.append((f"{name}[{t.name}]", expr, lb, ub))
            cons.append((f"mean_lift[{t.name}]", W["mean_lift"] - disc.integrals[0] / lift_scale, 0.0, 0.0))
            cons.append((f"mean_power[{t.name}]", W["mean_power"] - disc.integrals[1] / power_scale, 0.0, 0.0))
            # time-ordered points: the collocation states (Radau: the last of each interval is the next node)
            Xc, tk, hk = W["Xc"], W["tk"], W["hk"]
            times = ca.vertcat(*[tk[k] + tau[j] * hk[k] for k in range(N) for j in range(1, d + 1)])
            pts_all.append(ca.Function(f"points_{t.name}", [theta.flat, wj.flat, par.flat], [Xc[:3, :], times]))
            # Fourier integrals by the collocation quadrature: a_n = 2 int y sin(2 pi n t), b_n = 2 int y cos
            wq = ca.vertcat(*[hk[k] * B[j] for k in range(N) for j in range(1, d + 1)])

            def phasor(row, n, Xc=Xc, times=times, wq=wq):
                y = Xc[row, :].T
                a = 2 * ca.sum1(wq * y * ca.sin(2 * math.pi * n * times))
                b = 2 * ca.sum1(wq * y * ca.cos(2 * math.pi * n * times))
                # A cos(x + g): b = A cos g, a = -A sin g;  A sin(x + g): a = A cos g, b = A sin g
                return (b, -a) if an.fourier_basis == "cos" else (a, b)

            def mul_conj(u, v):  # u * conj(v)
                return (u[0] * v[0] + u[1] * v[1], u[1] * v[0] - u[0] * v[1])

            P_phi, P_psi, P_th2 = phasor(0, 1), phasor(2, 1), phasor(1, 2)
            ref = P_phi if an.deviation_phase == "raw" else (P_phi[0] ** 2 - P_phi[1] ** 2, 2 * P_phi[0] * P_phi[1])
            phasors = {"gamma_phi_deg": P_phi, "delta_psi_deg": mul_conj(P_psi, P_phi),
                       "delta_theta_deg": mul_conj(P_th2, ref)}
            ext = {}
            for a, row in _ANGLE_ROW.items():
                y = Xc[row, :].T
                for kind, sign in (("max", 1.0), ("min", -1.0)):
                    sel = P[f"sel_{kind}_{a}[{t.name}]"]
                    ext[(a, kind)] = sign * _vertex(sign * y, times, sel)
            deg = 180.0 / math.pi
            weight_factor = self.morphology.m_body / phys["m_body"] if "m_body" in phys else 1.0
            F = {
                "L": an.lift_wings * W["mean_lift"] * weight_factor,
                "PL": W["mean_lift"] / W["mean_power"],
                "stroke_amp_deg": 0.5 * deg * (ext[("phi", "max")] - ext[("phi", "min")]),
                "rotation_amp_deg": 0.5 * deg * (ext[("psi", "max")] - ext[("psi", "min")]),
                "deviation_amp_deg": 0.5 * deg * (ext[("theta", "max")] - ext[("theta", "min")]),
                "deviation_max_deg": deg * ext[("theta", "max")],
                "deviation_min_deg": deg * ext[("theta", "min")],
                "A_phi1_deg": deg * ca.sqrt(P_phi[0] ** 2 + P_phi[1] ** 2 + _EPS),
                "A_psi1_deg": deg * ca.sqrt(P_psi[0] ** 2 + P_psi[1] ** 2 + _EPS),
            }
            for f, z in phasors.items():
                F[f] = deg * ca.atan2(z[1], z[0] + _EPS)
            feats_all.append(ca.vertcat(*[F[f] for f in FEATURES]))
            for f in FEATURES:
                v, wgt = P[f"value:{f}[{t.name}]"], P[f"weight:{f}[{t.name}]"]
                if f in PHASE_FEATURES:
                    z = phasors[f]
                    c, s = ca.cos(v / deg), ca.sin(v / deg)
                    # the model's phase relative to the target's, wrapped, in deg
                    rel = deg * ca.atan2(c * z[1] - s * z[0], c * z[0] + s * z[1] + _EPS)
                    residuals.append(wgt * rel)
                else:
                    residuals.append(wgt * (F[f] - v))
                self.residual_index.append((t.name, f))
            means_all.append(ca.Function(f"means_{t.name}", [theta.flat, wj.flat, par.flat],
                                         [disc.integrals[:2]]))
        z = ca.vertcat(*[wj.flat for wj in blocks])
        x = ca.vertcat(theta.flat, z)
        r = ca.vertcat(*residuals)
        g_parts, lbg, ubg = [], [], []
        for name, expr, lb, ub in cons:
            e = ca.vec(expr)
            g_parts.append(e)
            lbg.append(np.broadcast_to(np.asarray(lb, float), (e.numel(),)))
            ubg.append(np.broadcast_to(np.asarray(ub, float), (e.numel(),)))
        g = ca.vertcat(*g_parts)
        self.theta, self.blocks, self.par = theta, blocks, par
        self.n_theta = theta.size
        self.lbg, self.ubg = np.concatenate(lbg), np.concatenate(ubg)
        self.equality = bool(np.all(self.lbg == self.ubg))
        n = x.numel()
        self.lbx, self.ubx = np.full(n, -math.inf), np.full(n, math.inf)
        for i, name in enumerate(self.theta_names):
            lo, hi = self.bounds(name)
            s = self.scale(name)
            self.lbx[i], self.ubx[i] = lo / s, hi / s
        off = self.n_theta
        self.block_offsets = []
        for wj, disc in zip(blocks, self.discs):
            self.block_offsets.append(off)
            for name, v in disc.lbx.items():
                self.lbx[off + wj.indices(name).ravel(order="F")] = v
            for name, v in disc.ubx.items():
                self.ubx[off + wj.indices(name).ravel(order="F")] = v
            for blk in ("X", "Xc"):  # the model's range (ocp.simulate.shooting.MOTION_RANGE)
                idx = wj.indices(blk)
                for row, b in ((0, math.pi), (1, math.pi / 2), (2, math.pi)):
                    self.lbx[off + idx[row, :]], self.ubx[off + idx[row, :]] = -b, b
            off += wj.size
        f = ca.sumsqr(r)
        nlp = {"x": x, "p": par.flat, "f": f, "g": g}
        o = self.options
        ipopt = {"ipopt.print_level": int(o.print_level), "print_time": False, "ipopt.tol": o.tol,
                 "ipopt.constr_viol_tol": o.tol, "ipopt.max_iter": int(o.max_iter), "ipopt.sb": "yes",
                 "ipopt.mumps_pivot_order": 5, "ipopt.mu_init": 1e-5, "show_eval_warnings": False}
        if o.nlp_cache is None:
            self.solver = ca.nlpsol("identify", "ipopt", nlp, ipopt)
            self.cache_hit = None
        else:
            from ocp.cache import NLPCache
            cache = NLPCache(o.nlp_cache or None)
            self.solver = cache.nlpsol("identify", nlp, ipopt)
            self.cache_hit = cache.hits == 1
        self._f = ca.Function("chi2", [x, par.flat], [f])
        self._r = ca.Function("residuals", [x, par.flat], [r])
        self._feats = [ca.Function("features", [x, par.flat], [fe]) for fe in feats_all]
        self._means = means_all
        self._points = pts_all
        # the implicit-function Jacobian: dG/dz, dG/dtheta, dr/dz, dr/dtheta
        self._graph = (x, par.flat, g, z, theta.flat, r)
        self._jac_fn = None

    # --- parameters -----------------------------------------------------------------------
    def par_values(self, targets, selections: dict) -> np.ndarray:
        vals = {}
        for t in targets:
            for c in PARAM_NAMES:
                vals[f"{c}[{t.name}]"] = t.coefficient(c)
            for f in FEATURES:
                ft = t.feature(f)
                vals[f"value:{f}[{t.name}]"] = ft.value if ft else 0.0
                vals[f"weight:{f}[{t.name}]"] = 1.0 / ft.sigma if ft else 0.0
            for a in _ANGLE_ROW:
                for kind in ("max", "min"):
                    sel = np.zeros(self.M)
                    sel[selections[(t.name, a, kind)]] = 1.0
                    vals[f"sel_{kind}_{a}[{t.name}]"] = sel
        return self.par.pack(vals)

    def _check_targets(self, targets):
        targets = tuple(targets)
        if [t.name for t in targets] != [t.name for t in self.targets]:
            raise ValueError(f"targets must be {[t.name for t in self.targets]} (the NLP was built for them)")
        return targets

    def _selections(self, w: np.ndarray, par: np.ndarray) -> dict:
        out = {}
        for t, fn in zip(self.targets, self._points):
            j = self.targets.index(t)
            wj = w[self.block_offsets[j]:self.block_offsets[j] + self.blocks[j].size]
            pts = np.array(fn(w[:self.n_theta], wj, par)[0])
            for a, row in _ANGLE_ROW.items():
                out[(t.name, a, "max")] = int(np.argmax(pts[row]))
                out[(t.name, a, "min")] = int(np.argmin(pts[row]))
        return out

    def physical_model(self, values: dict) -> Model:
        """The numeric model (no symbols) at fitted shared model quantities."""
        changes = {}
        for n in self.share:
            if n in _SYMBOL:
                v = float(values[n])
                changes[_SYMBOL[n]] = 0.75 - v / math.pi if n == "C_rot" else v
            elif n == "m_body":
                changes["m_body"] = float(values[n])
        key = tuple(sorted(changes.items()))
        if key not in self._models:
            self._models[key] = build_model(self.conventions, self.morphology.with_(**changes))
        return self._models[key]

    def coefficients(self, target: Target, values: dict) -> dict:
        """k_s, k_r, k_d and the effective C_in of one target at ``values``."""
        out = {}
        for c in PARAM_NAMES:
            if c in self.share:
                out[c] = float(values[c])
            elif c in self.free:
                out[c] = float(values[f"{c}[{target.name}]"])
            else:
                out[c] = target.coefficient(c)
        out["C_in"] *= float(values.get("drive_scale", 1.0))
        return out

    # --- guesses --------------------------------------------------------------------------
    def initial_guess(self, targets, values: dict | None = None, orbits: dict | None = None) -> np.ndarray:
        """Decision vector: theta at ``values`` (default start values), each orbit from
        ``orbits[target] = (t, x)`` or the last wingbeat of a transient from rest."""
        values = {n: self.start_value(n) for n in self.theta_names} | dict(values or {})
        w = np.zeros(self.lbx.size)
        for i, n in enumerate(self.theta_names):
            w[i] = values[n] / self.scale(n)
        sim = None
        for j, t in enumerate(targets):
            coef = self.coefficients(t, values)
            if orbits and t.name in orbits:
                ts, xs = orbits[t.name]
            else:
                sim = sim or self.helpers(values)["guess"]
                tr = sim.run(**coef)
                if not tr.success:
                    raise ValueError(f"target {t.name}: no start orbit, the transient from rest at "
                                     f"{coef} {tr.status}; give other start values")
                ts, xs = tr.last_cycles(1)
            ts = np.mod(np.asarray(ts, float), 1.0)
            order = np.argsort(ts, kind="stable")
            ts, xs = ts[order], np.asarray(xs, float)[:, order]

            def x_of_t(tq, ts=ts, xs=xs):
                tq = np.mod(np.asarray(tq, float), 1.0)
                return np.vstack([np.interp(tq, ts, xs[i], period=1.0) for i in range(xs.shape[0])])

            pv = np.array([coef["k_s"], coef["k_r"], coef["k_d"], coef["C_in"]]
                          + [self._extra_value(n, values) for n in self.share if n in _SYMBOL])
            vals = self.discs[j].guess(x_of_t, pv)
            wj = self.blocks[j].pack(vals)
            off = self.block_offsets[j]
            w[off:off + wj.size] = wj
            q = np.array(self._means[j](w[:self.n_theta], wj, self.par_values(targets, self._zero_sel(targets))))
            wj[self.blocks[j].indices("mean_lift")] = q[0] / self.morphology.weight
            wj[self.blocks[j].indices("mean_power")] = q[1] / (self.morphology.weight * POWER_VELOCITY)
            w[off:off + wj.size] = wj
        return w

    @staticmethod
    def _extra_value(n, values):
        v = float(values[n])
        return 0.75 - v / math.pi if n == "C_rot" else v

    def _zero_sel(self, targets):
        return {(t.name, a, k): 0 for t in targets for a in _ANGLE_ROW for k in ("max", "min")}

    # --- solving --------------------------------------------------------------------------
    def fit(self, targets=None, *, guess=None, fixed: dict | None = None, check: bool = True,
            start: str = "", offsets: dict | None = None) -> IdentifyResult:
        """Least-squares fit of the free quantities, checked and corrected for the discretization.

        Parameters as :meth:`fit_once`; with ``check`` the orbits are checked and the fit is
        repeated with the targets shifted by the collocation-minus-shooting differences
        (``IdentifyOptions.corrections`` times at most, stopping when the shift changes by
        less than 5 % of a sigma). ``offsets``: shifts to start from (a profile uses its fit's).
        """
        targets = self._check_targets(targets or self.targets)
        offsets = dict(offsets or {})
        light = check and self.options.corrections > 0
        res = self.fit_once(_shifted(targets, offsets), guess=guess, fixed=fixed, check=check, start=start,
                            full=not light)
        res.offsets = dict(offsets)
        n = 0
        while check and res.success and res.orbits and n < self.options.corrections:
            new = dict(offsets)
            for o in res.orbits:
                t = next(tt for tt in targets if tt.name == o.target)
                for f in t.features:
                    diff = res.nlp_features[o.target][f.name] - o.features[f.name]
                    if f.name in PHASE_FEATURES:
                        diff = wrap_deg(diff)
                    new[(o.target, f.name)] = float(diff)
            change = max(abs(new.get(k, 0.0) - offsets.get(k, 0.0)) / next(
                tt for tt in targets if tt.name == k[0]).feature(k[1]).sigma for k in new)
            if change < 0.05:
                break
            offsets = new
            n += 1
            nxt = self.fit_once(_shifted(targets, offsets), guess=res, fixed=fixed, check=True, start=start,
                                full=False)
            if not nxt.success:
                break
            res = nxt
            res.offsets = dict(offsets)
        res.corrections = n
        res.targets = tuple(targets)
        if light and res.success and res.orbits:  # the full checks of the reported orbits
            tic = time.perf_counter()
            res.orbits = [self.complete_check(o, res.values) for o in res.orbits]
            for row in res.residuals:
                o = next(o for o in res.orbits if o.target == row["target"])
                row["fitted_checked"] = o.features.get(row["feature"], math.nan)
                row["verdict"] = o.verdict
            res.check_s += time.perf_counter() - tic
        # the residuals against the GIVEN targets (not the shifted ones)
        chi2 = 0.0
        for row in res.residuals:
            t = next(tt for tt in targets if tt.name == row["target"])
            ft = t.feature(row["feature"])
            row["target_value"] = ft.value
            row["offset"] = offsets.get((row["target"], row["feature"]), 0.0)
            if "fitted_checked" in row:
                d = row["fitted_checked"] - ft.value
                if row["feature"] in PHASE_FEATURES:
                    d = wrap_deg(d)
                row["weighted_residual_checked"] = d / ft.sigma
                chi2 += row["weighted_residual_checked"] ** 2
        res.chi2_checked = chi2 if res.orbits else math.nan
        return res

    def fit_once(self, targets=None, *, guess=None, fixed: dict | None = None, check: bool = True,
                 start: str = "", full: bool = True) -> IdentifyResult:
        """One least-squares fit of the free quantities (those in ``fixed`` held at its values).

        Parameters
        ----------
        targets : sequence of Target, optional
            Same names and order as the built ones (default: those).
        guess : IdentifyResult or ndarray, optional
            Warm start; default :meth:`initial_guess`.
        fixed : dict, optional
            ``name -> value`` of free quantities to hold (profiles, Jacobian checks).
        check : bool
            Check every orbit (shooting re-solve, Floquet, transient from rest).
        """
        targets = self._check_targets(targets or self.targets)
        fixed = dict(fixed or {})
        bad = [n for n in fixed if n not in self.theta_names]
        if bad:
            raise ValueError(f"cannot fix {bad}: not free (free: {list(self.theta_names)})")
        if isinstance(guess, IdentifyResult):
            w0 = guess.w.copy()
        elif guess is None:
            w0 = self.initial_guess(targets, values=fixed)
        else:
            w0 = np.asarray(guess, float).copy()
        lbx, ubx = self.lbx.copy(), self.ubx.copy()
        for n, v in fixed.items():
            i = self.theta_names.index(n)
            lbx[i] = ubx[i] = w0[i] = float(v) / self.scale(n)
        w0 = np.clip(w0, lbx, ubx)
        sel = self._selections(w0, self.par_values(targets, self._zero_sel(targets)))
        tic = time.perf_counter()
        iters, passes, status, seen = 0, 0, "not solved", []
        for passes in range(1, self.options.selection_passes + 1):
            par = self.par_values(targets, sel)
            args = dict(x0=w0, p=par, lbx=lbx, ubx=ubx, lbg=self.lbg, ubg=self.ubg)
            try:
                with reraise_interrupt(), one_thread():  # Ctrl-C during the solve: not a failed solve
                    sol = self.solver(**args)
            except RuntimeError as err:
                status = f"failed: {str(err).strip().splitlines()[-1] if str(err).strip() else 'error'}"
                break
            stats = self.solver.stats()
            status = stats.get("return_status", "unknown")
            iters += int(stats.get("iter_count", 0))
            w0 = np.array(sol["x"]).ravel()
            new = self._selections(w0, par)
            seen.append(sel)
            # stop when settled, or when the extreme hops back to a point already tried (two
            # neighbours nearly level: either parabola's vertex gives the same extreme)
            if new == sel or new in seen or not stats.get("success", False):
                break
            sel = new
        solve_s = time.perf_counter() - tic
        par = self.par_values(targets, sel)
        ok = status in ("Solve_Succeeded", "Solved_To_Acceptable_Level") and bool(np.all(np.isfinite(w0)))
        values = {n: float(w0[i] * self.scale(n)) for i, n in enumerate(self.theta_names)}
        res = IdentifyResult(status=status, success=ok, values=values, fixed=fixed, targets=tuple(targets),
                             chi2=float(self._f(w0, par)), residuals=[], nlp_features={}, iterations=iters,
                             passes=passes, solve_s=solve_s, w=w0, par=par, start=start)
        r = np.array(self._r(w0, par)).ravel()
        for j, t in enumerate(targets):
            fv = np.array(self._feats[j](w0, par)).ravel()
            res.nlp_features[t.name] = dict(zip(FEATURES, fv.tolist()))
        for k, (tname, f) in enumerate(self.residual_index):
            t = next(tt for tt in targets if tt.name == tname)
            ft = t.feature(f)
            if ft is None:
                continue
            res.residuals.append(dict(target=tname, feature=f, unit=FEATURES[f][0], target_value=ft.value,
                                      sigma=ft.sigma, fitted_nlp=res.nlp_features[tname][f],
                                      weighted_residual=float(r[k])))
        if check and ok:
            tic = time.perf_counter()
            res.orbits = [self.check_orbit(t, res, full=full) for t in targets]
            for row in res.residuals:
                o = next(o for o in res.orbits if o.target == row["target"])
                row["fitted_checked"] = o.features.get(row["feature"], math.nan)
                row["verdict"] = o.verdict
            res.check_s = time.perf_counter() - tic
        return res

    def start_grid(self, factors=(0.5, 1.0, 2.0), max_starts: int = 27) -> list[dict]:
        """Start values: every combination of ``factors`` times the start value of each free
        quantity kind (one factor for a coefficient across targets), at most ``max_starts``
        (the plain start first)."""
        import itertools

        kinds = list(self.share) + list(self.free)
        combos = sorted(itertools.product(factors, repeat=len(kinds)),
                        key=lambda c: sum(abs(math.log(f)) for f in c))[:max_starts]
        starts = []
        for combo in combos:
            mult = dict(zip(kinds, combo))
            vals = {}
            for n in self.theta_names:
                v = self.start_value(n) * mult[n.split("[")[0]]
                lo, hi = self.bounds(n)
                vals[n] = float(np.clip(v, lo, hi))
            starts.append(vals)
        return starts

    def fit_starts(self, starts, targets=None) -> tuple[IdentifyResult, list[IdentifyResult]]:
        """:meth:`fit` from each start (a dict of free values), best first by verdict then chi^2.

        Returns the best fit whose every orbit is accepted (stable with the margin, reached
        from rest), or the best converged one when none is, and every attempt (starts whose
        transient from rest failed are recorded as failed attempts).
        """
        attempts = []
        for k, vals in enumerate(starts):
            label = ", ".join(f"{n}={v:.4g}" for n, v in vals.items())
            try:
                w0 = self.initial_guess(self._check_targets(targets or self.targets), values=vals)
            except ValueError as err:
                attempts.append(IdentifyResult(status=f"failed: {err}", success=False, values=dict(vals), fixed={},
                                               chi2=math.nan, residuals=[], nlp_features={}, start=label))
                continue
            attempts.append(self.fit(targets, guess=w0, start=label))
        ok = [a for a in attempts if a.success]
        if not ok:
            return attempts[0], attempts
        good = [a for a in ok if a.all_accepted]
        best = min(good or ok, key=lambda a: a.chi2_checked if math.isfinite(a.chi2_checked) else a.chi2)
        return best, attempts

    def orbit(self, result: IdentifyResult, j: int, n: int = 200) -> tuple:
        """(t, x) of target j's collocation orbit on a uniform grid of one wingbeat."""
        wj = result.w[self.block_offsets[j]:self.block_offsets[j] + self.blocks[j].size]
        vals = self.blocks[j].unpack(wj)
        t = np.linspace(0.0, 1.0, n + 1)
        return t, self.discs[j].trajectory(vals, t)

    def helpers(self, values: dict) -> dict:
        """Numeric model, shooting NLP, transient simulators and one-period integrator at these
        shared values, built once per distinct value (``physical_model``)."""
        model = self.physical_model(values)
        key = id(model)
        if key not in self._helpers:
            from ocp.periodic.floquet import OnePeriod
            self._helpers[key] = dict(
                model=model, shooter=shooting_solver(model, analysis=self.options.analysis),
                transient=Simulator(model, self.options.verification.transient),
                guess=Simulator(model, ShootingOptions(n_wingbeats=40, n_average=1, analysis=self.options.analysis)),
                one=OnePeriod(model.ode, 1.0, n_grid=DENSE_GRID, rtol=1e-10, atol=1e-10))
        return self._helpers[key]

    def check_orbit(self, target: Target, result: IdentifyResult, full: bool = True) -> OrbitCheck:
        """Shooting re-solve, Floquet multipliers, transient from rest and measured features of one orbit.

        ``full=False`` (the defect corrections' intermediate checks): only the shooting re-solve
        and the features measured on it; verdict "not checked".
        """
        j = self.targets.index(next(t for t in self.targets if t.name == target.name))
        h = self.helpers(result.values)
        coef = self.coefficients(target, result.values)
        pv = np.array([coef[c] for c in PARAM_NAMES])
        t, x = self.orbit(result, j)
        nlp = result.nlp_features[target.name]
        L, PL = nlp["L"], nlp["PL"]
        shooter = h["shooter"]
        shot = shooter.solve(**coef, guess=(t, x), check=False)
        change = max(abs(shot.L - L) / max(abs(L), 1e-12), abs(shot.PL - PL) / max(abs(PL), 1e-12)) \
            if shot.success else math.inf
        if shot.success and change <= 0.02:
            x0, t0 = shooter.start_state(shot), shot.t0
            L, PL = shot.L, shot.PL
            note = f"single shooting from the collocation orbit: L and PL moved {100 * change:.2g} %"
        else:
            x0, t0 = x[:, 0], 0.0
            note = (f"kept the collocation orbit: single shooting {shot.status}" if not shot.success else
                    f"kept the collocation orbit: single shooting moved L or PL by {100 * change:.2g} % > 2 %")
        chk = h["one"].check(x0, pv, t0)
        feats = measured_features(chk.t, chk.x, self.options.analysis)
        feats.update(L=L, PL=PL)
        light = OrbitCheck(target=target.name, coefficients=coef, verdict="not checked", stable=None,
                           max_floquet_modulus=math.nan, periodicity_residual=float(chk.residual), refine_note=note,
                           L=float(L), PL=float(PL), L_transient=math.nan, PL_transient=math.nan,
                           transient_status="not run", features=feats, t=chk.t, x=chk.x, x0=np.asarray(x0, float),
                           t0=float(t0))
        return self.complete_check(light, result.values) if full else light

    def complete_check(self, light: OrbitCheck, values: dict) -> OrbitCheck:
        """Floquet multipliers, the transient from rest and the verdict of a light check's orbit."""
        h = self.helpers(values)
        coef = light.coefficients
        pv = np.array([coef[c] for c in PARAM_NAMES])
        try:
            with reraise_interrupt():
                floquet = h["shooter"].checker.floquet(light.x0, pv, light.t0)
        except RuntimeError:
            floquet = None
        tr = h["transient"].run(**coef)
        vo = self.options.verification
        verdict = vo.judge(light.L, light.PL, light.periodicity_residual, floquet, tr).verdict
        if light.periodicity_residual > vo.refine_tol:
            verdict += f" (periodicity residual {light.periodicity_residual:.1e} > {vo.refine_tol:g})"
        return replace(light, verdict=verdict, stable=None if floquet is None else bool(floquet.max_modulus < 1.0),
                       max_floquet_modulus=math.nan if floquet is None else float(floquet.max_modulus),
                       L_transient=float(tr.L), PL_transient=float(tr.PL), transient_status=tr.status)

    # --- identifiability ------------------------------------------------------------------
    def residual_jacobian(self, result: IdentifyResult) -> np.ndarray:
        """d(weighted residuals)/d(free quantities) [1/unit] at a fit, by the implicit function theorem.

        Rows follow the residuals of the targets' features (``result.residuals`` order);
        the collocation equations define the orbits as functions of the free quantities
        (a square system), the extreme points stay those of the fit.
        """
        if not self.equality:
            raise RuntimeError("the identification NLP has inequality constraints; the implicit Jacobian needs equalities")
        if self._jac_fn is None:  # built on first use
            x, p, g, z, th, r = self._graph
            self._jac_fn = ca.Function("ift_jacobian", [x, p], [ca.jacobian(g, z), ca.jacobian(g, th),
                                                                 ca.jacobian(r, z), ca.jacobian(r, th)])
        Gz, Gt, Rz, Rt = (_to_sparse(m) for m in self._jac_fn(result.w, result.par))
        dz = -splinalg.spsolve(Gz.tocsc(), Gt.toarray())
        dz = dz.reshape(Gz.shape[0], -1)
        J = Rz @ dz + Rt.toarray()
        targets = result.targets or self.targets
        rows = [k for k, (tn, f) in enumerate(self.residual_index)
                if next(t for t in targets if t.name == tn).feature(f) is not None]
        scales = np.array([self.scale(n) for n in self.theta_names])
        return np.asarray(J)[rows] / scales[None, :]

    def identifiability(self, result: IdentifyResult) -> Identifiability:
        """Singular values of the weighted feature Jacobian and linearized standard deviations."""
        J = self.residual_jacobian(result)
        vals = np.array([result.values[n] for n in self.theta_names])
        rel = J * np.where(vals != 0, vals, 1.0)[None, :]
        _, s, vt = np.linalg.svd(rel, full_matrices=False)
        full = np.zeros(len(self.theta_names))
        full[:s.size] = s
        rank = int(np.sum(full > 1e-8 * max(full.max(), 1e-300)))
        JTJ = J.T @ J
        try:
            cov = np.linalg.inv(JTJ) if rank == len(self.theta_names) else None
        except np.linalg.LinAlgError:
            cov = None
        std = {n: (float(math.sqrt(max(cov[i, i], 0.0))) if cov is not None else math.inf)
               for i, n in enumerate(self.theta_names)}
        cond = float(full.max() / full.min()) if full.min() > 0 else math.inf
        return Identifiability(self.theta_names, J, full, vt.T, std, cond, rank)

    def profile(self, result: IdentifyResult, name: str, grid=None, n: int = 7, span: float | None = None,
                std: float | None = None, targets=None, extend: int = 4) -> Profile:
        """Refit with ``name`` fixed on a grid, walking outward from the fit on each side.

        Parameters
        ----------
        grid : array, optional
            Values [unit]; default ``n`` points over ``value * (1 +- span)``, with ``span`` from
            three linearized standard deviations (``std``), clipped to 2-50 %.
        extend : int
            On a side where Delta chi^2 has not reached 3.84 at the last grid point, up to this
            many further points, each twice as far out as the previous step, until it does or
            a bound is reached (the linearized width can be far too small on a flat side).
        """
        if name not in self.theta_names:
            raise ValueError(f"cannot profile {name!r}: not free (free: {list(self.theta_names)})")
        v0 = result.values[name]
        if grid is None:
            if span is None:
                sd = std if std is not None else math.inf
                span = float(np.clip(3 * sd / abs(v0), 0.02, 0.5)) if v0 != 0 and math.isfinite(sd) else 0.5
            base = abs(v0) if v0 != 0 else 1.0
            grid = v0 + base * np.linspace(-span, span, n)
        lo, hi = self.bounds(name)
        grid = np.unique(np.clip(np.asarray(grid, float), lo, hi))
        fitted = _shifted(targets or result.targets or self.targets, result.offsets)
        j = self.theta_names.index(name)
        points = {v0: (result.chi2, "the fit", {k: v for k, v in result.values.items() if k != name})}
        for sign in (1.0, -1.0):
            side = sorted((g for g in grid if sign * (g - v0) > 1e-12 * (abs(v0) or 1.0)), key=lambda g: abs(g - v0))
            prev, before, last, inner, extra = result, None, v0, v0, 0
            while side or extra < extend:
                if side:
                    value = side.pop(0)
                else:  # extend a side that has not crossed the threshold yet
                    crossed = any(sign * (g - v0) > 0 and c - result.chi2 >= CHI2_95
                                  for g, (c, _, _) in points.items() if math.isfinite(c))
                    step = abs(last - inner) if last != inner else abs(last - v0)
                    value = float(np.clip(last + sign * 2 * step, lo, hi))
                    if crossed or not step > 0 or value == last:
                        break
                    extra += 1
                guess = prev.w
                if before is not None and abs(prev.w[j] - before.w[j]) > 0:  # secant predictor along the path
                    ratio = (value / self.scale(name) - prev.w[j]) / (prev.w[j] - before.w[j])
                    guess = np.clip(prev.w + ratio * (prev.w - before.w), self.lbx, self.ubx)
                fit = self.fit_once(fitted, guess=guess, fixed={name: value}, check=False)
                points[value] = (fit.chi2 if fit.success else math.nan, fit.status,
                                 {k: v for k, v in fit.values.items() if k != name})
                inner, last = last, value
                if fit.success:
                    prev, before = fit, prev
        grid = np.array(sorted(points))
        chi2 = np.array([points[g][0] for g in grid])
        status = [points[g][1] for g in grid]
        others = [points[g][2] for g in grid]
        best = float(np.nanmin(chi2)) if np.any(np.isfinite(chi2)) else result.chi2
        ci = _crossings(grid, chi2 - best, v0, CHI2_95)
        where = f"[{grid.min():.4g}, {grid.max():.4g}]"
        if all(math.isfinite(c) for c in ci):
            verdict = f"identifiable: 95 % CI [{ci[0]:.4g}, {ci[1]:.4g}]"
        elif not any(math.isfinite(c) for c in ci):
            verdict = f"NOT identifiable from these features: Delta chi^2 < {CHI2_95:.2f} over the whole profile {where}"
        else:
            side = "lower" if not math.isfinite(ci[0]) else "upper"
            known = ci[1] if side == "lower" else ci[0]
            verdict = (f"bounded on one side only: {'upper' if side == 'lower' else 'lower'} 95 % limit {known:.4g}, "
                       f"no {side} limit within the profile {where}")
        return Profile(name, grid, chi2, status, best, ci, verdict, others)


def _shifted(targets, offsets: dict):
    """Targets with each value plus its offset (collocation minus shooting feature; same sigmas)."""
    if not offsets:
        return tuple(targets)
    return tuple(t.with_values({f.name: f.value + offsets.get((t.name, f.name), 0.0) for f in t.features})
                 for t in targets)


def _vertex(y, times, sel):
    """Value of the parabola's vertex through the selected point and its neighbours (cyclic)."""
    M = y.shape[0]
    nxt = ca.vertcat(y[1:], y[0])
    prv = ca.vertcat(y[M - 1], y[:M - 1])
    t_n = ca.vertcat(times[1:], times[0] + 1.0)
    t_p = ca.vertcat(times[M - 1] - 1.0, times[:M - 1])
    y1, y2, y3 = ca.dot(sel, prv), ca.dot(sel, y), ca.dot(sel, nxt)
    t1, t2, t3 = ca.dot(sel, t_p), ca.dot(sel, times), ca.dot(sel, t_n)
    s1, s2 = (y2 - y1) / (t2 - t1), (y3 - y2) / (t3 - t2)
    a = (s2 - s1) / (t3 - t1)  # <= 0 at a maximum
    slope = s1 + a * (t2 - t1)  # derivative at t2
    return y2 - slope ** 2 / (4 * a - 1e-9)


def _to_sparse(m) -> sparse.csc_matrix:
    m = ca.DM(m)
    rows, cols = m.sparsity().get_triplet()
    return sparse.csc_matrix((np.array(m.nonzeros()), (rows, cols)), shape=m.shape)


def _crossings(grid, dchi2, v0, level):
    lo = hi = math.nan
    order = np.argsort(grid)
    g, c = grid[order], dchi2[order]
    below = g <= v0
    gl, cl = g[below][::-1], c[below][::-1]  # from the fit outward
    prev_g, prev_c = v0, 0.0
    for gi, ci in zip(gl, cl):
        if not math.isfinite(ci):
            continue
        if ci >= level:
            lo = prev_g + (level - prev_c) * (gi - prev_g) / (ci - prev_c) if ci != prev_c else gi
            break
        prev_g, prev_c = gi, ci
    prev_g, prev_c = v0, 0.0
    for gi, ci in zip(g[~below], c[~below]):
        if not math.isfinite(ci):
            continue
        if ci >= level:
            hi = prev_g + (level - prev_c) * (gi - prev_g) / (ci - prev_c) if ci != prev_c else gi
            break
        prev_g, prev_c = gi, ci
    return (lo, hi)


DENSE_GRID = 400
"""Intervals of the uniform grid an orbit's features are measured on."""


def dense_orbit(model: Model, result: PeriodicResult, coefficients: dict, n: int = DENSE_GRID) -> tuple:
    """``(t, x)`` of a checked shooting orbit integrated by CVODES (rtol 1e-10) from its start, on ``n + 1`` points.

    ``t = result.t0 + linspace(0, 1, n + 1)`` (absolute time: the phases refer to the drive).
    """
    from ocp.periodic.floquet import OnePeriod

    one = OnePeriod(model.ode, 1.0, n_grid=n, rtol=1e-10, atol=1e-10)
    chk = one.check(result.x_check[:, 0], np.array([float(coefficients[c]) for c in PARAM_NAMES]), result.t0)
    return chk.t, chk.x


def measured_features(t, x, analysis: Analysis | None = None) -> dict:
    """Every feature of :data:`FEATURES` but L and PL, measured on one sampled wingbeat.

    Parameters
    ----------
    t : array (N+1,)
        Uniform grid over one wingbeat, end point included [wingbeats].
    x : array (>=3, N+1)
        phi, theta, psi [rad] on it.
    analysis : ocp.analysis.Analysis, optional
        Fourier basis and phase reference (default ``Analysis()``).

    Returns
    -------
    dict
        Half peak-to-peak amplitudes and deviation extremes on the grid [deg]; first harmonics
        and phases by :func:`ocp.fourier.fourier_table` (its delta_theta with the
        deviation's 2nd harmonic, as in the NLP).
    """
    an = analysis or Analysis()
    t, x = np.asarray(t, float), np.asarray(x, float)
    deg = np.degrees(x[:3, :-1])
    ft = fourier_table(t[:-1], x[:, :-1], an.fourier_basis, an.deviation_phase)
    from ocp.fourier import fit_fourier
    fits = {a: fit_fourier(t[:-1], deg[i], 5, an.fourier_basis) for a, i in _ANGLE_ROW.items()}
    g_phi = math.degrees(fits["phi"].phases[0])
    g_th2 = math.degrees(fits["theta"].phases[1])
    ref = g_phi if an.deviation_phase == "raw" else 2 * g_phi
    return {
        "stroke_amp_deg": 0.5 * float(np.ptp(deg[0])), "rotation_amp_deg": 0.5 * float(np.ptp(deg[2])),
        "deviation_amp_deg": 0.5 * float(np.ptp(deg[1])), "deviation_max_deg": float(deg[1].max()),
        "deviation_min_deg": float(deg[1].min()), "A_phi1_deg": ft["A_phi1_deg"], "A_psi1_deg": ft["A_psi1_deg"],
        "gamma_phi_deg": ft["gamma_phi_deg"], "delta_psi_deg": ft["delta_psi_deg"],
        "delta_theta_deg": wrap_deg(g_th2 - ref),
    }


def synthesize(coefficients: dict, conventions: Conventions | None = None, morphology: Morphology | None = None,
               collocation: Collocation | None = None, analysis: Analysis | None = None
               ) -> tuple[dict, PeriodicResult]:
    """Every feature of the periodic orbit at known coefficients, measured independently of the fit.

    The orbit is found by collocation from the transient from rest (:class:`ocp.periodic.problem.PeriodicProblem`,
    default 40 x 4), re-solved by CVODES single shooting (residual 1e-6), and its features are
    measured on a uniform grid (:func:`measured_features`) and by the shooting quadratures (L, PL):
    the synthetic targets of a recovery test.

    Returns
    -------
    (dict, PeriodicResult)
        Feature name -> value (:data:`FEATURES` units), and the orbit.
    """
    from ocp.periodic.problem import PeriodicProblem, SolverOptions

    conv = conventions or Conventions()
    model = build_model(conv, morphology)
    solver = PeriodicProblem(model, options=SolverOptions(n_grid=400), analysis=analysis).transcribe(
        collocation or Collocation(n_intervals=40, degree=4))
    col = solver.solve(**{c: float(coefficients[c]) for c in PARAM_NAMES})
    if not col.success:
        raise ValueError(f"no periodic orbit at {coefficients}: {col.status}")
    ref, note = refine_by_shooting(model, col, solver=shooting_solver(model, analysis=analysis))
    if ref is col:
        raise ValueError(f"the orbit at {coefficients} could not be refined by shooting: {note}")
    feats = measured_features(*dense_orbit(model, ref, coefficients), analysis)
    feats.update(L=ref.L, PL=ref.PL)
    return feats, ref
