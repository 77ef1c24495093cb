"""Every open modelling choice of the model, as one frozen object.

The paper's equations were lost in extraction (see MODEL.md in the paper folder). Each field
of :class:`Conventions` is one of those open choices (or a numerical device whose limit is
the exact model). Its docstring gives the default and the reason for it; flip one with
``Conventions().with_(name=value)`` and rebuild the model to see what it changes.

Only choices of the physics are here: what changes the trajectory. How its numbers are
read off (L's wing count, PL's mean, amplitude, Table IV's Fourier basis and phase
reference) is ``ocp.analysis.Analysis``; the Table III amplitude bound is a constraint of the
optimization problem, ``ocp.optimize.options.StiffnessOptions.amplitude_bound``.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace

_CHOICES = {
    "drive_reference": ("f_omega", "f_squared"),
    "euler_sequence": ("zxy", "zyx"),
    "chord_side": (-1, 1),
    "aoa_range": ("paper", "folded"),
    "rotational_force_point": ("centre_of_pressure", "mid_chord", "translational_resultant"),
    "joint_torques": ("generalized", "vector_sum"),
    "span_integration": ("exact", "blade_element"),
    "added_mass": ("none", "flat_plate", "flat_plate_no_munk", "flat_plate_axis_acceleration"),
}
THIN_AIRFOIL = "thin_airfoil"
"""``Conventions.rotational_coefficient``'s named value: the paper's thin-airfoil ``pi (3/4 - x0)``;
any other value is a number."""
KE2021_ROTATIONAL_COEFFICIENT = 0.775
"""``Conventions.rotational_coefficient``'s default [-]: Ke, Zhang, Shi & Chen 2021's constant
(their C_R = 1.55 with a factor 1/2 rho, i.e. 0.775 in our ``C_rot rho |U| w_y c^2``), the
published coefficient that predicts the measured fruit fly's pitch timing (docs/validation.md)."""
NAME_OR_NUMBER = {"rotational_coefficient": (THIN_AIRFOIL,)}
"""Fields that take one of these names or else a number (a command line's ``--set NAME=VALUE``
reads any other text of them as a float)."""
MAX_BLADE_ELEMENTS = 20_000
"""Largest ``Conventions.n_blade_elements``: each element is built into the symbolic model, so
more is a typo that would end in a MemoryError (the studies use at most a few hundred)."""
MAX_SMOOTHING = 0.1
"""Largest ``Conventions.smoothing`` [rad per wingbeat]: 1e-2 of the stroke's peak rate; beyond it
the smooth abs/sign stop approximating the model (see the field)."""


READINGS = {
    "paper-implied": {},
    "paper-pitch": {"rotational_coefficient": THIN_AIRFOIL},
    "literal": {"drive_reference": "f_squared", "rotational_coefficient": THIN_AIRFOIL},
}
"""Named readings of the paper: the Conventions fields each one changes from the defaults (the
analysis fields they change are ``ocp.analysis.READINGS``)."""


class OpenChoices:
    """What a frozen dataclass of named open choices provides (``Conventions`` here, and
    ``ocp.analysis.Analysis``): each discrete field checked against ``_choices``, the named
    readings of ``_readings``, copies with choices flipped, and its fields as data."""

    _choices: dict = {}
    _readings: dict = {}

    def _check_choices(self):
        for name, allowed in self._choices.items():
            value = getattr(self, name)
            if value not in allowed:
                raise ValueError(f"{type(self).__name__}.{name} must be one of {allowed}, got {value!r}")

    @classmethod
    def _named(cls, name: str):
        try:
            changes = cls._readings[name]
        except KeyError:
            raise ValueError(f"unknown reading {name!r}; choose one of {', '.join(cls._readings)}") from None
        return cls(**changes)

    def with_(self, **changes):
        """A copy with some choices flipped (unknown names raise TypeError)."""
        return replace(self, **changes)

    def as_dict(self) -> dict:
        """Plain dict of every choice, for run records."""
        return asdict(self)

    @classmethod
    def choices(cls) -> dict:
        """The allowed values of every discrete choice."""
        return dict(cls._choices)

    @classmethod
    def field_names(cls) -> list[str]:
        return [f.name for f in fields(cls)]


@dataclass(frozen=True)
class Conventions(OpenChoices):
    """The open choices of MODEL.md, with defaults (choice numbers refer to MODEL.md).

    Attributes
    ----------
    drive_reference : {"f_omega", "f_squared"}
        (0) The torque the input coefficient is measured in: ``tau_0 = C_in I_xx f omega``
        with ``omega = 2 pi f`` (``"f_omega"``, default, the paper-implied reading) or the
        literal ``tau_0 = C_in I_xx f^2`` (``"f_squared"``). The springs keep ``I_xx f^2``
        either way (the resonant ``k_s = (2 pi)^2 I_zz / I_xx = 33.92`` confirms it), so only
        the drive changes, by 2 pi. Why the default is not literal: a model-independent
        energy bound. The mean input power of a sinusoidal torque is at most
        ``tau_0 Phi omega / 2`` (torque in phase with the stroke velocity, Phi the stroke
        amplitude); with the literal tau_0 at R3's C_in = 21 and Phi = 72.2 deg that is
        7.8e-6 W per wing, while the paper's own R3 lift and PL (L = 1.56, PL = 0.3141 s/m)
        need lift / PL = 4.9e-5 W, 6.3 times more (close to 2 pi). No aerodynamics can make
        the literal drive deliver the paper's R3 (``studies.audit.power_audit`` repeats this for
        every case). See :meth:`Conventions.reading`.
    euler_sequence : {"zxy", "zyx"}
        (1) ``"zxy"``: R = Rz(phi) Rx(theta) Ry(psi), stroke about body Z, deviation about
        the intermediate x, rotation about the span y. Default because its angular velocity
        has exactly the two-term pattern of the paper's garbled lines. ``"zyx"`` pitches
        before deviating (R = Rz(phi) Ry(psi) Rx(theta)).
    chord_side : {-1, +1}
        (2) Side of the leading edge (the pitch axis) on which the chord lies: -1 puts the
        trailing edge at z < 0, below the leading edge of the vertical wing at rest. Default
        -1: the wing then hangs stably under gravity, and the paper's rotational force, written
        with a plus sign along +x, is the thin-airfoil force of a plate on that side. It sets
        at once the sign of the product of inertia, of the centre of mass and pressure, and of
        the damping arm.
    aoa_range : {"paper", "folded"}
        (3) ``"paper"``: alpha in [0, pi] (trailing edge first beyond pi/2) with the Dickinson
        fits evaluated as written and the centre of pressure ``c (0.82 alpha/pi + 0.05)``
        from the leading edge. ``"folded"``: alpha folded to [0, pi/2] by the plate's symmetry,
        lift turned to the normal-force side and the centre of pressure measured from the edge
        that leads. Default ``"paper"``, the literal reading. Both orient lift towards the side
        of a real plate's normal force wherever the fit's C_L has the plate's sign; with
        ``"paper"`` the fit, used beyond its measured 0-90 deg, has the wrong sign just above
        90 deg (90 < alpha < 91.7 deg, where C_L(90) = 0.10 instead of 0) and beyond 168.6 deg,
        so lift points the wrong way there (R3 spends 2 % of its cycle in the first band).
    rotational_force_point : {"centre_of_pressure", "mid_chord", "translational_resultant"}
        (4) Where the rotational (Sane & Dickinson) force acts along the chord: ``h`` or ``1/2``
        chords behind the leading edge, so ``(h - x0) c`` or ``(1/2 - x0) c`` behind the pitch
        axis, on every strip; or ``"translational_resultant"``: the whole rotational force at the
        chordwise point where the translational force's resultant acts, ``int r^2 c (h - x0) c dr /
        int r^2 c dr`` behind the axis, as Ke et al. 2021 write it (their ``Y_cp`` for both). Default
        the centre of pressure: the paper names no other point for aerodynamic loads.
    joint_torques : {"generalized", "vector_sum"}
        (5) ``"generalized"``: each spring and the input act on their own Euler angle (virtual
        work of massless gimbal joints). ``"vector_sum"``: the paper's sum of three torque
        vectors along the Euler axes, projected by the equations of motion (not conservative
        when the axes are not orthogonal, i.e. when theta != 0). Default ``"generalized"``:
        physics wins.
    span_integration : {"exact", "blade_element"}
        Span integrals by the closed-form chord moments (default: exact, because the angle
        of attack does not depend on span) or by explicit blade-element quadrature.
    n_blade_elements : int
        Number of span elements (and chord points for the damping) with ``"blade_element"``,
        1 to :data:`MAX_BLADE_ELEMENTS`: each element is its own piece of the symbolic
        model, so a count far beyond what converges (a few hundred) only exhausts memory.
    smoothing : float
        Velocity scale [rad per wingbeat] of the smooth replacements of abs, sign and atan2
        at zero velocity (``|v| -> sqrt(v^2 + eps^2)``). 0 gives the exact, non-smooth model,
        whose derivatives are undefined at rest. Default 1e-3, about 1e-4 of the peak stroke
        rate, so that integrators and Ipopt see finite, continuous derivatives. At most
        :data:`MAX_SMOOTHING` (0.1): the scale must stay far below the angular rates of a
        wingbeat (~10 rad per wingbeat); beyond that the smooth abs and sign no longer
        approximate |v| and sign(v) but replace them, and the aerodynamic loads vanish (at
        1e6 the studies reported rows of status ok with L = 0.001).
    include_aerodynamics, include_gravity : bool
        Switches for verification (aerodynamics off: a conservative system). Both on by default.
    added_mass : {"none", "flat_plate", "flat_plate_no_munk", "flat_plate_axis_acceleration"}
        The inertia of the air the wing carries along (:mod:`dynamics.added_mass`).
        ``"flat_plate"``: each span element carries the 2-D flat plate's added mass,
        ``pi/4 rho c^2`` normal to it at mid-chord and ``pi/128 rho c^4`` in pitch about
        mid-chord (the quasi-steady term of Sane & Dickinson 2002 and Whitney & Wood 2010),
        written as a kinetic energy ``1/2 omega . A omega`` so that it adds ``A`` to the inertia
        tensor in the equations of motion (Kirchhoff's load, with each strip's in-plane reaction
        and Munk moment ``-omega x A omega``). ``"flat_plate_no_munk"``: the same strips' normal
        force ``-pi/4 rho c^2 dv_n/dt`` at mid-chord and pitch inertia only, as peer
        blade-element models write the added mass (``M = -A omega'``): flipping to it drops the
        gyroscopic ``-omega x (A omega)`` and ``-omega x P`` terms, which do no work, so the
        energy balance is the same but the wing and its air no longer conserve angular momentum
        (it is not an inertia). ``"flat_plate_axis_acceleration"``: the strips' normal force
        from the inertial acceleration of their pitch-axis point, Ke et al. 2021's form (it keeps
        the ``a_yz w_x w_y`` part of the Munk term and drops ``a_zz w_x w_z``; neither energy nor
        angular momentum is conserved), there to express that peer. Default ``"none"``: the paper's quasi-steady model has no
        added-mass term. It is independent of ``include_aerodynamics``, which switches
        the translational, rotational and damping terms; with those off and ``"flat_plate"``
        the wing moves in an ideal fluid and the system stays conservative.
    rotational_coefficient : "thin_airfoil" or float
        The coefficient ``C_rot`` [-] of the rotational force ``C_rot rho |U| w_y c^2 dr``
        (Sane & Dickinson 2002, ``dynamics.aerodynamics.RotationalForce``). A nonzero finite
        number: a fitted constant, the same on every strip and for every pitch axis. Default
        :data:`KE2021_ROTATIONAL_COEFFICIENT` (0.775: Ke et al. 2021 use 1.55 with a factor 1/2
        rho in their formula). ``"thin_airfoil"``: ``C_rot = pi (3/4 - x0)`` on every strip,
        with ``x0`` the strip's pitch-axis chord fraction (``Morphology.x0_hat`` or a planform
        table's axis), the thin-airfoil value the paper's model takes (3/4 pi on its
        leading-edge axis; the readings ``paper-pitch`` and ``literal``). The default is not the
        paper's because of the measured fruit fly: of the forms whose loads conserve the air's
        impulse and energy, it is the one whose pitch reverses with the measured wingbeat's,
        which the paper's coefficient does not (``python -m studies.validate``; the rule and
        the numbers are docs/validation.md section 5). A
        negative number turns the force the other way, against thin-airfoil theory's sign; it
        is there to express a peer's equation as written (Ke et al.'s rotational moment,
        ``-C_R/2 rho psi' |U| Y_cp ...``, opposes the pitch rate wherever their centre of
        pressure lies ahead of their axis, which in our frame is ``-0.775``). A number changes
        the size of the rotational force and its moments from thin-airfoil theory's, and
        removes their dependence on the pitch axis.
    """

    drive_reference: str = "f_omega"
    euler_sequence: str = "zxy"
    chord_side: int = -1
    aoa_range: str = "paper"
    rotational_force_point: str = "centre_of_pressure"
    joint_torques: str = "generalized"
    span_integration: str = "exact"
    n_blade_elements: int = 200
    smoothing: float = 1e-3
    include_aerodynamics: bool = True
    include_gravity: bool = True
    added_mass: str = "none"
    rotational_coefficient: str | float = KE2021_ROTATIONAL_COEFFICIENT

    _choices = _CHOICES
    _readings = READINGS

    def __post_init__(self):
        self._check_choices()
        if not (isinstance(self.n_blade_elements, int) and 1 <= self.n_blade_elements <= MAX_BLADE_ELEMENTS):
            raise ValueError(f"Conventions.n_blade_elements must be an integer from 1 to {MAX_BLADE_ELEMENTS} "
                             f"(dynamics.conventions.MAX_BLADE_ELEMENTS), got {self.n_blade_elements!r}")
        if not (math.isfinite(self.smoothing) and 0 <= self.smoothing <= MAX_SMOOTHING):
            raise ValueError(f"Conventions.smoothing must be a finite number in [0, {MAX_SMOOTHING:g}] rad per "
                             f"wingbeat (beyond it the smooth abs/sign replace the physics; "
                             f"dynamics.conventions.MAX_SMOOTHING), got {self.smoothing!r}")
        c = self.rotational_coefficient
        if c != THIN_AIRFOIL:
            if isinstance(c, bool) or not isinstance(c, (int, float)) or not (math.isfinite(c) and c != 0):
                raise ValueError(f"Conventions.rotational_coefficient must be {THIN_AIRFOIL!r} or a nonzero finite "
                                 f"number, got {c!r}")
            # an integer would write "2" where the equal float writes "2.0": equal specs, different digests
            object.__setattr__(self, "rotational_coefficient", float(c))

    @classmethod
    def reading(cls, name: str) -> "Conventions":
        """The physics of a named reading of the paper.

        ``"paper-implied"`` (the default ``Conventions()``): ``tau_0 = C_in I_xx f omega``,
        the drive scale the paper's own lift and power loading require by an energy balance
        (see ``drive_reference``); every other choice at its default.
        ``"literal"``: ``tau_0 = C_in I_xx f^2`` as MODEL.md reads the lost equation; the
        drive is then 2 pi weaker, and L >= 1 is out of reach at the paper's C_in = 17-27.
        A reading also fixes how Table IV is measured (its Fourier basis): those choices are
        ``ocp.analysis.Analysis``, and ``ocp.analysis.reading(name)`` gives both.
        """
        return cls._named(name)

    @property
    def drive_factor(self) -> float:
        """``tau_0 / (C_in I_xx f^2)``: 2 pi for ``"f_omega"``, 1 for the literal ``"f_squared"``."""
        return 2 * math.pi if self.drive_reference == "f_omega" else 1.0

    def reading_name(self) -> str:
        """The named reading these conventions are, or ``"custom"``."""
        return next((n for n in READINGS if self == Conventions.reading(n)), "custom")
