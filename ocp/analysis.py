"""What is measured of a wingbeat: the analysis choices, apart from the model's physics.

The paper's text leaves open, besides the physics (``dynamics.Conventions``), how its
numbers are read off a motion: how many wings share the lift in L, which mean PL is, what
"amplitude" means, and the basis and phase reference of Table IV's Fourier series. None of
them changes a trajectory; each changes what is reported of it. They are one frozen object,
:class:`Analysis`, handed to what measures: ``ShootingOptions.analysis`` (the transients),
``PeriodicProblem(analysis=...)`` (L of the periodic NLPs), ``StiffnessOptions.analysis``
and the Fourier tables. The Table III amplitude bound is a constraint of the optimization
problem, not a way of measuring, and lives in ``StiffnessOptions.amplitude_bound``.

A named reading of the paper fixes choices on both sides: :func:`reading` gives its
``(Conventions, Analysis)`` pair.
"""
from __future__ import annotations

from dataclasses import dataclass, fields, is_dataclass, replace

from dynamics import Conventions
from dynamics.conventions import OpenChoices

_CHOICES = {
    "lift_wings": (2, 1),
    "power_loading": ("ratio_of_means", "mean_of_ratios"),
    "amplitude_definition": ("half_peak_to_peak", "first_harmonic"),
    "fourier_basis": ("sin", "cos"),
    "deviation_phase": ("raw", "per_harmonic"),
}

READINGS = {
    "paper-implied": {},
    "paper-pitch": {},
    "literal": {"fourier_basis": "sin"},
}
"""Named readings of the paper: the Analysis fields each changes from the defaults (their
Conventions changes are ``dynamics.conventions.READINGS``; the two tables name the same
readings)."""


@dataclass(frozen=True)
class Analysis(OpenChoices):
    """How the numbers of a wingbeat are measured (choice numbers refer to MODEL.md).

    Attributes
    ----------
    lift_wings : {2, 1}
        (6) L = lift_wings * mean lift of the simulated wing / weight. Default 2: the insect
        has two mirrored wings.
    power_loading : {"ratio_of_means", "mean_of_ratios"}
        (6) PL = mean lift / mean input power (default: the instantaneous ratio is singular
        where the power crosses zero), or the cycle mean of the instantaneous ratio, sampled.
    amplitude_definition : {"half_peak_to_peak", "first_harmonic"}
        (7) What "amplitude" means: half the peak-to-peak excursion (default, the Table III
        bound then keeps the angle itself within +-bound for a centred motion), or the first
        Fourier amplitude.
    fourier_basis : {"sin", "cos"}
        (8) Table IV basis: ``A_n cos(n w t + gamma_n)`` (``"cos"``, default, paper-implied) or
        ``A_n sin(n w t + gamma_n)`` as printed (``"sin"``, the literal reading). Only the
        phases gamma_n differ (by 90 deg; the offsets delta_psi, delta_theta do not). Why the
        default is not as printed: an energy balance on the paper's own numbers
        (``studies.audit.phase_audit``). The stroke's first harmonic alone carries the input
        power, ``P = -tau_0 w A_1 cos(gamma_phi) / 2`` in the cosine basis and ``-tau_0 w A_1
        sin(gamma_phi) / 2`` in the sine basis; with Table IV's A_phi1, gamma_phi and the
        paper-implied drive, the paper's power lift / PL (category means) is 0.96-1.03 times
        the cosine-basis value for all twelve optima A1-B6, and 0.70-3.49 times the
        sine-basis one.
    deviation_phase : {"raw", "per_harmonic"}
        (8) delta_theta = gamma_theta - gamma_phi with gamma_theta the phase of the
        deviation's base harmonic as fitted (``"raw"``, default, literal), or referred to the
        same harmonic of the stroke (gamma_theta_n - n gamma_phi_1), which does not depend on
        the time origin.
    """

    lift_wings: int = 2
    power_loading: str = "ratio_of_means"
    amplitude_definition: str = "half_peak_to_peak"
    fourier_basis: str = "cos"
    deviation_phase: str = "raw"

    _choices = _CHOICES
    _readings = READINGS

    def __post_init__(self):
        self._check_choices()

    @classmethod
    def reading(cls, name: str) -> "Analysis":
        """The analysis choices of a named reading of the paper (see :func:`reading`)."""
        return cls._named(name)


def reading(name: str) -> tuple[Conventions, Analysis]:
    """``(Conventions.reading(name), Analysis.reading(name))``: a named reading of the paper.

    ``"paper-implied"``: ``tau_0 = C_in I_xx f omega`` and Table IV's phases in the cosine
    basis (both required by energy balances on the paper's numbers); ``"literal"``: ``tau_0 =
    C_in I_xx f^2`` and the sine basis as printed. See ``Conventions.drive_reference`` and
    :attr:`Analysis.fourier_basis`.
    """
    return Conventions.reading(name), Analysis.reading(name)


def reading_name(conventions: Conventions, analysis: Analysis) -> str:
    """The named reading ``(conventions, analysis)`` is, or ``"custom"``."""
    return next((n for n in READINGS if (conventions, analysis) == reading(n)), "custom")


def with_analysis(options, analysis: Analysis):
    """A copy of a (frozen dataclass) options object with every ``Analysis`` inside it replaced.

    Walks the dataclass fields of ``options`` (e.g. ``SweepOptions.shooting``,
    ``GANelderMeadOptions.shooting``, ``StiffnessOptions.verification.transient``) so that a study sets its
    ``--reading``/``--set`` analysis in one call, whatever options it runs. Objects that hold no
    ``Analysis`` come back unchanged (the same object).
    """
    if not isinstance(analysis, Analysis):
        raise TypeError(f"analysis must be an ocp.analysis.Analysis, got {type(analysis).__name__}")
    if not is_dataclass(options) or isinstance(options, type) or isinstance(options, Analysis):
        return options
    changes = {}
    for f in fields(options):
        if not f.init:
            continue
        value = getattr(options, f.name)
        if isinstance(value, Analysis):
            if value != analysis:
                changes[f.name] = analysis
        else:
            new = with_analysis(value, analysis)
            if new is not value:
                changes[f.name] = new
    return replace(options, **changes) if changes else options


def coerce(value, owner: str) -> Analysis:
    """``value`` as an :class:`Analysis` for the ``analysis`` field of the options ``owner``:
    an Analysis as is, its ``as_dict`` dict (a run record, a round trip) rebuilt; else TypeError."""
    if isinstance(value, dict):
        value = Analysis(**value)
    if not isinstance(value, Analysis):
        raise TypeError(f"{owner}.analysis must be an ocp.analysis.Analysis, got {type(value).__name__}")
    return value
