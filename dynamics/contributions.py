"""Aerodynamic terms as pluggable contributions to the loads, the mass matrix and the forcing.

Each aerodynamic term is one :class:`Contribution`: given the wing's motion
(:class:`WingMotion`: angular velocity ``omega`` in the wing frame [rad/s] and, for terms that
depend on it, the angular acceleration ``omega_dot`` [rad/s^2] as a CasADi symbol), it returns
its :class:`Load`, a force [N] and a moment about the root [N m] in the wing frame, and the
kinetic energy it stores in the air [J] (nonzero only for an inertia-like term).

A term may be linear in ``omega_dot`` (added mass). :func:`split_acceleration` then writes its
load as ``F0 + F_ddq q''`` and ``M0 + M_ddq q''`` with ``omega_dot = f^2 (J q'' + J' q')``, and
:class:`dynamics.equations.Dynamics` moves ``-J^T M_ddq / (I_xx f^2)`` into the mass matrix and
``M0`` into the forcing (docs/model.md, section 6a). The outputs (lift, aerodynamic power,
``F_body``, ``M_aero``) evaluate such a load at the solved accelerations. A term that does not
depend on ``omega_dot`` leaves the mass matrix as it is.

A term gives its span integral twice: in closed form (:meth:`Contribution.integrated`, with
the chord moments ``Morphology.chord_moment``) and for one span element
(:meth:`Contribution.element`). ``Conventions.span_integration`` picks one, and the tests
check that they agree. :func:`assemble` sums the active terms: their closed forms in the
order of :func:`registered`, or, element by element, every term's load on that element.

Registration is by discovery. A module of the ``dynamics`` package that defines
``CONTRIBUTIONS``, a tuple of :class:`Contribution` subclasses, takes part. Each class says
through :meth:`Contribution.selected` whether a given ``Conventions`` switches it on. Adding
a term therefore touches its own module, its ``Conventions`` option and its tests, and
nothing here or in the equations of motion. Modules are visited in alphabetical order, and
each module's terms in the order of its tuple. Summing in this fixed order keeps the model
deterministic bit for bit.
"""
from __future__ import annotations

import importlib
import pkgutil
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class Load:
    """One term's aerodynamic load on the wing (or on one span element).

    Attributes
    ----------
    F : casadi (3,)
        Force on the wing in the wing frame [N].
    M : casadi (3,)
        Moment about the wing root in the wing frame [N m].
    energy : casadi scalar or float
        Kinetic energy the term stores in the air [J]. It is 0 for a circulatory or dissipative
        term, and the added mass's ``1/2 omega . A omega`` for the added mass. The energy output
        adds it, so that an inertia-like term keeps a conservative system conservative.
    """

    F: Any
    M: Any
    energy: Any = 0.0


@dataclass
class SpanElement:
    """One blade element: midpoint radius ``r`` [m] from the stroke axis, width ``dr`` [m], chord
    ``c`` [m] and pitch-axis position ``x0`` [-] (chords behind the leading edge, the element's
    ``Morphology.pitch_axis``: a number, or a CasADi symbol when ``x0_hat`` is symbolic).

    ``cache`` holds the quantities that the terms share on this element (the flow direction,
    for example), so that each is built once in the expression graph (see :meth:`WingMotion.shared`).
    """

    r: float
    dr: float
    c: float
    x0: Any
    cache: dict

    def shared(self, key: str, make):
        """``make()`` once per element and key, then the same expression for every term."""
        if key not in self.cache:
            self.cache[key] = make()
        return self.cache[key]


class WingMotion:
    """The wing's motion as the contributions see it.

    Parameters
    ----------
    omega : casadi SX (3,)
        Angular velocity in the wing frame [rad/s].
    morph : Morphology or dynamics.equations.SymbolicMorphology
    conv : Conventions

    Attributes
    ----------
    omega : casadi SX (3,)
        As given [rad/s].
    omega_dot : casadi SX (3,)
        A free symbol standing for the angular acceleration in the wing frame [rad/s^2]. A load
        may depend on it linearly, and :func:`split_acceleration` substitutes it.
    eps : float
        The smoothing velocity ``Conventions.smoothing * f`` [rad/s].
    """

    def __init__(self, omega, morph, conv):
        self.omega, self.morph, self.conv = omega, morph, conv
        self.omega_dot = ca.SX.sym("omega_dot", 3)
        self.eps = conv.smoothing * morph.f
        self.cache: dict = {}

    def shared(self, key: str, make):
        """``make()`` once per motion and key: an expression that several terms share."""
        if key not in self.cache:
            self.cache[key] = make()
        return self.cache[key]


class Contribution:
    """Base class of an aerodynamic term.

    A subclass sets ``name``, overrides :meth:`selected` (which reads its ``Conventions``
    option), :meth:`integrated` (the closed-form span integral) and :meth:`element` (the
    load on one span element), and is listed in its module's ``CONTRIBUTIONS`` tuple.

    Parameters
    ----------
    morph : Morphology or dynamics.equations.SymbolicMorphology
        Numbers, or CasADi symbols for the fields that ``build_model(symbolic=...)`` names.
    conv : Conventions
    """

    name = "contribution"

    def __init__(self, morph, conv):
        self.morph, self.conv = morph, conv

    @classmethod
    def selected(cls, conv) -> bool:
        """Whether ``conv`` switches this term on."""
        raise NotImplementedError

    def integrated(self, motion: WingMotion) -> Load:
        """The load on the whole wing, span integral in closed form."""
        raise NotImplementedError

    def element(self, motion: WingMotion, element: SpanElement) -> Load:
        """The load on one span element (moment about the root)."""
        raise NotImplementedError


def _modules():
    import dynamics

    return sorted(m.name for m in pkgutil.iter_modules(dynamics.__path__) if not m.ispkg)


def registered() -> tuple:
    """Every :class:`Contribution` subclass that a module of ``dynamics`` lists in ``CONTRIBUTIONS``.

    Modules come in alphabetical order, and each module's classes in the order of its tuple.
    """
    found = []
    for name in _modules():
        module = importlib.import_module(f"dynamics.{name}")
        for cls in getattr(module, "CONTRIBUTIONS", ()):
            if not (isinstance(cls, type) and issubclass(cls, Contribution)):
                raise TypeError(f"dynamics.{name}.CONTRIBUTIONS must list Contribution subclasses, got {cls!r}")
            found.append(cls)
    return tuple(found)


def active(morph, conv) -> list:
    """The terms that ``conv`` switches on, built for ``morph``, in the order of :func:`registered`."""
    return [cls(morph, conv) for cls in registered() if cls.selected(conv)]


def blade_element_nodes(morph, n: int):
    """Midpoints [m from the stroke axis], widths [m], chords [m] and pitch axes [-] of ``n`` equal
    span elements over ``[r0, r0 + R]``.

    The pitch axes are ``morph.pitch_axis`` at the midpoints, or ``morph.x0_hat`` itself (so a
    symbolic ``x0_hat`` stays a symbol) when the axis does not vary along the span.
    """
    edges = np.linspace(0.0, 1.0, n + 1)
    mid = 0.5 * (edges[1:] + edges[:-1])
    x0 = [float(v) for v in morph.pitch_axis(mid)] if morph.axis_varies else [morph.x0_hat] * n
    return morph.r0 + mid * morph.R, np.diff(edges) * morph.R, morph.chord(mid), x0


def assemble(terms, motion: WingMotion) -> Load | None:
    """The sum of the terms' loads and energies, or None when ``terms`` is empty.

    ``Conventions.span_integration = "exact"`` sums the closed forms term by term. With
    ``"blade_element"``, the loop runs over the ``n_blade_elements`` span elements, and each
    element adds every term's load in turn.
    """
    if not terms:
        return None
    conv = motion.conv
    if conv.span_integration == "exact":
        loads = [t.integrated(motion) for t in terms]
        F, M, E = loads[0].F, loads[0].M, loads[0].energy
        for load in loads[1:]:
            F, M, E = F + load.F, M + load.M, _add(E, load.energy)
        return Load(F, M, E)
    F, M, E = ca.DM.zeros(3), ca.DM.zeros(3), 0.0
    for r, dr, c, x0 in zip(*blade_element_nodes(motion.morph, conv.n_blade_elements)):
        element = SpanElement(r, dr, c, x0, {})
        for t in terms:
            load = t.element(motion, element)
            F, M, E = F + load.F, M + load.M, _add(E, load.energy)
    return Load(F, M, E)


def _add(a, b):
    """``a + b`` that leaves an expression untouched by a float zero (no node in the graph)."""
    if isinstance(b, (int, float)) and b == 0:
        return a
    if isinstance(a, (int, float)) and a == 0:
        return b
    return a + b


@dataclass(frozen=True)
class SplitLoad:
    """A load written as affine in the accelerations ``q''`` [rad per wingbeat^2].

    ``F = F0 + F_ddq @ q''`` [N] and ``M = M0 + M_ddq @ q''`` [N m]. ``F_ddq`` and ``M_ddq``
    are None when the load does not depend on the acceleration. ``energy`` is the load's [J].
    """

    F0: Any
    M0: Any
    F_ddq: Any
    M_ddq: Any
    energy: Any

    @property
    def depends_on_acceleration(self) -> bool:
        return self.M_ddq is not None

    def at(self, ddq):
        """``(F, M)`` at the accelerations ``ddq`` (3) [N, N m]."""
        if not self.depends_on_acceleration:
            return self.F0, self.M0
        return self.F0 + self.F_ddq @ ddq, self.M0 + self.M_ddq @ ddq


def split_acceleration(load: Load, motion: WingMotion, J, Jdot_dq, f: float) -> SplitLoad:
    """Substitute ``omega_dot = f^2 (J q'' + J' q')`` in a load that is affine in ``omega_dot``.

    Parameters
    ----------
    load : Load
        Possibly a function of ``motion.omega_dot``.
    motion : WingMotion
    J : casadi SX (3, 3)
        Euler axes in the wing frame, ``w_hat = J q'`` [-].
    Jdot_dq : casadi SX (3,)
        ``J' q'`` [rad per wingbeat^2].
    f : float
        Wingbeat frequency [Hz], which turns rad per wingbeat^2 into rad/s^2.

    Returns
    -------
    SplitLoad
        A load that does not depend on ``omega_dot`` comes back unchanged, with no new node
        in the expression graph.

    Raises
    ------
    ValueError
        If the load is not affine in ``omega_dot``.
    """
    wd = motion.omega_dot
    FM = ca.vertcat(load.F, load.M)
    if not ca.depends_on(FM, wd):
        if isinstance(load.energy, ca.SX) and ca.depends_on(load.energy, wd):
            raise ValueError("a contribution's energy must not depend on the angular acceleration")
        return SplitLoad(load.F, load.M, None, None, load.energy)
    jac = ca.jacobian(FM, wd)
    if ca.depends_on(jac, wd):
        raise ValueError("an aerodynamic contribution must be affine in the angular acceleration omega_dot")
    dwd_dddq = f ** 2 * J  # rad/s^2 per rad/wingbeat^2
    wd0 = f ** 2 * Jdot_dq
    FM0 = ca.substitute(FM, wd, wd0)
    FM_ddq = jac @ dwd_dddq
    return SplitLoad(FM0[:3], FM0[3:], FM_ddq[:3, :], FM_ddq[3:, :], load.energy)
