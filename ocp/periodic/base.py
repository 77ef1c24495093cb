"""What a transcription of the periodic wingbeat provides (the contract of
:class:`ocp.periodic.problem.PeriodicProblem` with its methods).

The problem says what is free, constrained and optimized; a transcription says how the ODE is
discretized over one wingbeat, like rockit's ``ocp.method(...)``: :class:`ocp.periodic.collocation.Collocation`
(direct collocation) and :class:`ocp.periodic.multiple_shooting.MultipleShooting` (CVODES
shooting). A new method subclasses :class:`Transcription` and returns a :class:`Discretized`.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np


@dataclass
class Discretized:
    """What a transcription hands the periodic problem (CasADi expressions of ``w``).

    Attributes
    ----------
    constraints : list of (name, expr, lb, ub)
        Dynamics, continuity, periodicity, event conditions.
    integrals : casadi.MX or casadi.SX, (n_quad,)
        Integral over one wingbeat of the model's quad (lift [N], power [W], aero_power [W]).
    x0 : casadi.MX or casadi.SX, (6,)
        State at the cycle start ``t0``.
    t0 : casadi.MX, casadi.SX or float
        Start time of the cycle [wingbeats] (a float where it is not free).
    points : casadi.MX or casadi.SX, (6, M)
        States at every point where the transcription has them (for pointwise bounds).
    state_blocks : tuple of str
        ``w`` blocks whose rows are the 6 states (simple bounds go on these).
    guess : callable ``(x_of_t, p) -> dict``
        Decision blocks from a periodic function ``x_of_t(t) -> (6, len(t))``.
    trajectory : callable ``(values, t) -> (6, len(t))``
        The discrete solution at times ``t`` (taken mod 1).
    start : callable ``values -> float``
        Numeric ``t0`` of a solution.
    lbx, ubx : dict
        Simple bounds of the transcription's own blocks.
    keep : tuple
        Objects the NLP's functions need alive as long as it (e.g. Python callbacks).
    """

    constraints: list
    integrals: ca.MX | ca.SX
    x0: ca.MX | ca.SX
    t0: ca.MX | ca.SX | float
    points: ca.MX | ca.SX
    state_blocks: tuple
    guess: Callable[[Callable[[np.ndarray], np.ndarray], np.ndarray], dict]
    trajectory: Callable[[dict, np.ndarray], np.ndarray]
    start: Callable[[dict], float]
    lbx: dict
    ubx: dict
    keep: tuple = ()


class Transcription(ABC):
    """A discretization of one periodic wingbeat.

    Class attributes a transcription may set: ``sym_type`` (``casadi.SX`` by default, ``MX``
    when an integrator is embedded) and ``hessian`` (overrides ``SolverOptions.hessian``, e.g.
    "limited-memory" where CVODES second derivatives are slow).
    """

    sym_type = ca.SX
    hessian = None

    @abstractmethod
    def declare(self, w, n_x: int) -> None:
        """Add this transcription's decision blocks to ``w`` (an ``ocp.packing.NamedVector``)."""

    @abstractmethod
    def discretize(self, model, blocks: dict, p) -> Discretized:
        """The constraints, integrals and guess/trajectory maps of ``model`` over the blocks.

        Parameters
        ----------
        model : dynamics.Model
        blocks : dict
            Symbols of the decision blocks (declared by :meth:`declare`) and of the problem's.
        p : (4,) symbol
            The coefficients k_s, k_r, k_d, C_in.
        """

    @abstractmethod
    def describe(self) -> dict:
        """JSON-ready description (method, intervals, ...), recorded with every result."""
