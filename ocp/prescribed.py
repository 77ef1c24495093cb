"""Motions with prescribed angles: transients, periodic orbits, Floquet of the passive part,
and inverse dynamics when every angle is prescribed.

A model built with ``build_model(prescribed=...)`` (:mod:`dynamics.prescribed`) is an ordinary
six-state model, so the shooting :class:`ocp.simulate.shooting.Simulator` and the periodic
problem (:class:`ocp.periodic.problem.PeriodicProblem`, with collocation or shooting) work on
it unchanged. What this module adds:

- :func:`passive_floquet`: the multipliers of the passive angles alone (the passive block of
  the monodromy matrix, which is block diagonal: :mod:`dynamics.prescribed`);
- :func:`solve_periodic`: the periodic orbit from rest (a transient, then single shooting
  warm-started from its last wingbeat), checked by CVODES, with the passive multipliers;
- :func:`inverse_dynamics`: with all three angles prescribed, the joint torques that produce
  the motion, the cycle means of lift and power, L and PL, and the energy balance;
- :func:`drive_power`: the mean power a sinusoidal stroke torque of given amplitude and phase
  delivers on a given stroke.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from dynamics import Model
from dynamics.equations import PARAM_NAMES

from ocp.analysis import Analysis
from ocp.periodic.floquet import FloquetResult, OnePeriod
from ocp.simulate.shooting import (ShootingOptions, Simulator, SimulationResult, check_params, motion_outcome,
                                   outside_range, undefined_pl_reason)
from ocp.status import Outcome, Status


def _require_prescribed(model: Model, every: bool = False):
    pres = model.prescription
    if pres is None:
        raise ValueError("this model has no prescribed angle; build it with build_model(prescribed=Prescription(...))")
    if every and pres.passive:
        raise ValueError(f"inverse dynamics needs all three angles prescribed; passive: {', '.join(pres.passive)}")
    return pres


def passive_floquet(model: Model, monodromy) -> FloquetResult:
    """Floquet multipliers of the passive angles: eigenvalues of the monodromy's passive block.

    Parameters
    ----------
    model : dynamics.Model
        With or without a prescription (without one, all six states are passive).
    monodromy : array (6, 6) or FloquetResult
        ``dx(1)/dx(0)`` of the orbit.
    """
    M = monodromy.monodromy if isinstance(monodromy, FloquetResult) else np.asarray(monodromy, dtype=float)
    idx = list(model.passive_states)
    if not idx:
        raise ValueError("every angle is prescribed: there is no passive part to take multipliers of")
    return FloquetResult.from_monodromy(M[np.ix_(idx, idx)])


@dataclass
class PrescribedOrbit:
    """A periodic wingbeat with prescribed angles. Use the numbers only when :attr:`success`.

    Attributes
    ----------
    outcome : ocp.status.Outcome
        ``Status.OK`` (the orbit stays inside ``ocp.simulate.shooting.MOTION_RANGE`` and every
        number below is finite), or ``Status.FAILED`` with why (the transient, the periodic
        solve or its check failed, the orbit left the model's range, or a number is not finite,
        e.g. "PL is not finite (no input power)"); :attr:`status` is its text.
    params : dict
        k_s, k_r, k_d, C_in [-].
    transient : SimulationResult
        The transient from rest (``Model.rest_state``).
    t, x : ndarray
        One wingbeat of the orbit: times [wingbeats] (n + 1,), states (6, n + 1) [rad, rad/wb].
    L, PL : float
        Lift-to-weight ratio and power loading ``mean_lift / mean_input_power`` [s/m].
    mean_lift, mean_power, mean_aero_power : float
        Cycle means [N, W, W] of the simulated wing: lift, the sinusoidal drive's power on the
        stroke (the model's ``power`` output), aerodynamic power (< 0: dissipated).
    mean_input_power : float
        Cycle mean of the power all joints deliver (``Model.inverse``) [W]: the drive and the
        springs of the passive angles, and whatever a prescribed angle's joint must supply.
        Over a periodic orbit it equals ``-mean_aero_power``.
    joint_torque : ndarray (3, n + 1)
        Each joint's generalized torque on ``t`` [N m] (``Model.inverse``).
    lift : ndarray (n + 1,)
        Lift of the simulated wing on ``t`` [N].
    periodicity_residual : float
        max |x(1) - x(0)| after CVODES over one wingbeat [rad, rad/wb].
    floquet : FloquetResult or None
        Of the passive angles only (:func:`passive_floquet`).
    """

    outcome: Outcome
    params: dict
    transient: SimulationResult | None = None
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    x: np.ndarray = field(default_factory=lambda: np.zeros((6, 0)))
    L: float = math.nan
    PL: float = math.nan
    mean_lift: float = math.nan
    mean_power: float = math.nan
    mean_aero_power: float = math.nan
    mean_input_power: float = math.nan
    joint_torque: np.ndarray = field(default_factory=lambda: np.zeros((3, 0)))
    lift: np.ndarray = field(default_factory=lambda: np.zeros(0))
    periodicity_residual: float = math.nan
    floquet: FloquetResult | None = None

    @property
    def success(self) -> bool:
        return self.outcome.ok

    @property
    def status(self) -> str:
        """The outcome as the results files write it (``"ok"``, ``"failed: ..."``)."""
        return str(self.outcome)

    @property
    def max_floquet_modulus(self) -> float:
        return self.floquet.max_modulus if self.floquet is not None else math.nan


class PrescribedPeriodic:
    """The periodic orbit with prescribed angles, from rest, for any coefficients: its integrators
    and NLP built once for ``model`` and reused by every :meth:`solve` (a scan, a calibration).

    A transient of ``n_wingbeats`` from :meth:`dynamics.Model.rest_state` (CVODES), then the
    periodic problem (:class:`ocp.periodic.problem.PeriodicProblem`) warm-started from its last
    wingbeat, checked by CVODES over one wingbeat, and the passive multipliers.

    Parameters
    ----------
    model : dynamics.Model
        Built with ``prescribed=`` (some angles may stay passive).
    transcription : ocp.periodic.base.Transcription, optional
        How the periodic problem is discretized, e.g. ``Collocation(20, 4)``; default single
        shooting by CVODES (:func:`ocp.periodic.problem.shooting_solver`).
    n_wingbeats : int
    tol : float
        Shooting tolerance on x(1) - x(0) [rad, rad/wb].
    analysis : ocp.analysis.Analysis, optional
    n_grid : int
        Samples of the returned wingbeat.
    """

    def __init__(self, model: Model, *, transcription=None, n_wingbeats: int = 40, tol: float = 1e-8,
                 analysis: Analysis | None = None, n_grid: int = 200):
        from ocp.periodic.problem import PeriodicProblem, shooting_solver

        _require_prescribed(model)
        self.model, self.analysis, self.n_grid = model, analysis or Analysis(), n_grid
        self.simulator = Simulator(model, ShootingOptions(n_wingbeats=n_wingbeats, n_average=1,
                                                          analysis=self.analysis))
        self.solver = (shooting_solver(model, tol=tol, analysis=self.analysis) if transcription is None
                       else PeriodicProblem(model, analysis=self.analysis).transcribe(transcription))
        self.checker = OnePeriod(model.ode, 1.0, n_grid=n_grid)
        self._inverse = model.inverse.map(n_grid + 1)
        self._outputs = model.outputs.map(n_grid + 1)

    def solve(self, k_s, k_r, k_d, C_in) -> PrescribedOrbit:
        """The orbit at these coefficients [-] (the stiffness of a prescribed angle does not act).

        C_in = 0 is valid (no drive: a prescribed joint supplies the input power, so PL is
        defined); the transient then has no power loading of its own (its PL divides by the
        drive's power) and serves only as the periodic solve's guess.
        """
        model, n_grid = self.model, self.n_grid
        pv = check_params(k_s, k_r, k_d, C_in)
        params = dict(zip(PARAM_NAMES, pv.tolist()))
        tr = self.simulator.run(*pv)
        # only its motion is used (the guess): a transient whose PL is undefined (C_in = 0) will do
        if not tr.in_range:
            return PrescribedOrbit(Outcome(Status.FAILED, f"transient: {tr.status}"), params, tr)
        res = self.solver.solve(*pv, guess=tr.last_cycles(1))
        # its motion is what counts: PL of the periodic solve divides by the drive's power, which
        # is 0 at C_in = 0 where a prescribed joint drives the wing (PL is computed below)
        if not res.in_range:
            said = Outcome.parse(str(res.status))
            return PrescribedOrbit(Outcome(Status.FAILED, said.reason if said and said.reason else str(res.status)),
                                   params, tr)
        x0 = self.solver.start_state(res)
        chk = self.checker.check(x0, pv)
        if chk.status != "ok":
            return PrescribedOrbit(Outcome(Status.FAILED, f"check: {chk.status}"), params, tr)
        out = PrescribedOrbit(Outcome(Status.OK), params, tr, t=chk.t, x=chk.x, periodicity_residual=chk.residual)
        out.mean_lift, out.mean_power, out.mean_aero_power = (float(v) for v in chk.means[:3])
        # what the joints deliver: a prescribed joint supplies whatever its angle's motion needs,
        # so the drive's power (mean_power) is not the motion's input power
        tau, pj = self._inverse(chk.x, chk.t, pv)
        out.joint_torque = np.array(tau)
        out.lift = np.array(self._outputs(chk.x, chk.t, pv)[0]).ravel()
        out.mean_input_power = float(np.array(pj)[:, :-1].sum(axis=0).mean())
        out.L = self.analysis.lift_wings * out.mean_lift / model.morphology.weight
        out.PL = out.mean_lift / out.mean_input_power if out.mean_input_power != 0 else math.nan
        if model.passive_states:
            out.floquet = passive_floquet(model, self.checker.monodromy(x0, pv))
        out.outcome = self._outcome(out)
        return out

    @staticmethod
    def _outcome(out: PrescribedOrbit) -> Outcome:
        """OK only for an orbit inside the model's range whose every reported number is finite."""
        numbers = {name: getattr(out, name) for name in (
            "L", "PL", "mean_lift", "mean_power", "mean_aero_power", "mean_input_power", "periodicity_residual",
            "joint_torque", "lift")}
        if out.floquet is not None:
            numbers["Floquet multipliers"] = np.abs(out.floquet.multipliers)
        # the joints' power, whatever drives them: C_in = 0 is not the reason here
        return motion_outcome(outside_range(out.t, out.x), numbers, undefined_pl_reason(out.PL, out.mean_input_power))


def solve_periodic(model: Model, k_s, k_r, k_d, C_in, **options) -> PrescribedOrbit:
    """One orbit of :class:`PrescribedPeriodic` (``options`` are its own); build a
    :class:`PrescribedPeriodic` once instead to solve several coefficients of one model."""
    return PrescribedPeriodic(model, **options).solve(k_s, k_r, k_d, C_in)


@dataclass(frozen=True)
class InverseResult:
    """Inverse dynamics of a fully prescribed wingbeat (:func:`inverse_dynamics`).

    Attributes
    ----------
    t : ndarray (N,)
        Uniform samples of one wingbeat [wingbeats] (end point excluded).
    joint_torque : ndarray (3, N)
        Generalized torque of each joint (spring and muscle together) [N m], phi, theta, psi.
    joint_power : ndarray (3, N)
        Its power [W].
    lift, aero_power : ndarray (N,)
        Lift of the simulated wing [N] and aerodynamic power M_aero . omega [W] (< 0: dissipated).
    mean_lift, mean_input_power, mean_aero_power : float
        Cycle means [N, W, W]; the input power is the sum of the joints' (springs and inertia
        return what they take over a cycle, so it is what the muscles must deliver).
    L, PL : float
        ``lift_wings * mean_lift / weight`` and ``mean_lift / mean_input_power`` [s/m].
    energy_balance : float
        ``(mean_input_power + mean_aero_power) / |mean_aero_power|``: 0 for a periodic motion
        (power in = power dissipated), to the sampling's accuracy.
    """

    t: np.ndarray
    joint_torque: np.ndarray
    joint_power: np.ndarray
    lift: np.ndarray
    aero_power: np.ndarray
    mean_lift: float
    mean_input_power: float
    mean_aero_power: float
    L: float
    PL: float
    energy_balance: float

    def peak_torque(self) -> np.ndarray:
        """max |joint_torque| of each joint [N m] (3,)."""
        return np.max(np.abs(self.joint_torque), axis=1)


def inverse_dynamics(model: Model, k_s=0.0, k_r=0.0, k_d=0.0, C_in=0.0, *, n_samples: int = 2000,
                     analysis: Analysis | None = None) -> InverseResult:
    """Joint torques, lift and power of a motion whose three angles are all prescribed.

    The motion is periodic and smooth (Fourier series), so the uniform mean over
    ``n_samples`` points is spectrally accurate. The stiffnesses only split each joint's
    torque between spring and muscle; the joint torque and every mean do not depend on them
    or on ``C_in`` (the drive's power on the motion is :func:`drive_power`).

    Parameters
    ----------
    model : dynamics.Model
        Built with a prescription of phi, theta and psi.
    k_s, k_r, k_d, C_in : float
        Passed to the model's functions [-].
    n_samples : int
    analysis : ocp.analysis.Analysis, optional
        Its ``lift_wings`` counts the wings in L.
    """
    pres = _require_prescribed(model, every=True)
    analysis = analysis or Analysis()
    if not (isinstance(n_samples, (int, np.integer)) and n_samples >= 16):
        raise ValueError(f"n_samples must be an integer >= 16, got {n_samples!r}")
    pv = check_params(k_s, k_r, k_d, C_in)
    t = np.arange(n_samples) / n_samples
    X = np.column_stack([pres.state(tk) for tk in t])
    tau, pj = (np.array(v) for v in model.inverse.map(n_samples)(X, t, pv))
    out = model.outputs.map(n_samples)(X, t, pv)
    names = model.outputs.name_out()
    lift = np.array(out[names.index("lift")]).ravel()
    aero = np.array(out[names.index("aero_power")]).ravel()
    mean_lift, p_in, p_aero = float(lift.mean()), float(pj.sum(axis=0).mean()), float(aero.mean())
    return InverseResult(
        t=t, joint_torque=tau, joint_power=pj, lift=lift, aero_power=aero, mean_lift=mean_lift,
        mean_input_power=p_in, mean_aero_power=p_aero,
        L=analysis.lift_wings * mean_lift / model.morphology.weight,
        PL=mean_lift / p_in if p_in != 0 else math.nan,
        energy_balance=(p_in + p_aero) / abs(p_aero) if p_aero != 0 else math.nan)


def drive_power(model: Model, C_in: float, phase: float = 0.0, *, n_samples: int = 2000) -> float:
    """Mean power [W] of the torque ``tau_0 sin(2 pi t + phase)`` on the prescribed stroke.

    ``tau_0 = drive_factor C_in I_xx f^2`` (``Conventions.drive_reference``), the paper's input
    torque; ``phase`` [rad] shifts it (0: the model's own drive). Positive when the drive does
    work on the wing.
    """
    pres = _require_prescribed(model)
    if "phi" not in pres.angles:
        raise ValueError("drive_power needs the stroke phi prescribed")
    if not (math.isfinite(C_in) and math.isfinite(phase)):
        raise ValueError(f"C_in and phase must be finite, got {C_in!r}, {phase!r}")
    morph, conv = model.morphology, model.conventions
    t = np.arange(n_samples) / n_samples
    _, dphi, _ = pres.get("phi").derivatives(t)
    tau0 = conv.drive_factor * C_in * morph.torque_scale
    return float(np.mean(tau0 * np.sin(2 * np.pi * t + phase) * dphi * morph.f))


def calibrate_stiffness(model: Model, params: dict, name: str, measure, target: float, bracket, *,
                        rtol: float = 1e-6, ftol: float = 1e-4, max_iter: int = 40, **solve) -> tuple[float, PrescribedOrbit]:
    """The stiffness ``name`` at which ``measure(orbit)`` equals ``target``, and that orbit.

    Illinois regula falsi on ``log(stiffness)`` inside ``bracket``: each step solves the
    periodic orbit (:class:`PrescribedPeriodic`, built once) at the other coefficients of ``params``.

    Parameters
    ----------
    model : dynamics.Model or PrescribedPeriodic
        With some angles prescribed (or its orbit solver, to reuse one already built).
    params : dict
        k_s, k_r, k_d, C_in [-]; ``params[name]`` is ignored.
    name : {"k_s", "k_r", "k_d"}
    measure : callable
        ``PrescribedOrbit -> float``, monotonic in the stiffness over ``bracket`` (e.g. the
        passive pitch's first-harmonic amplitude, which falls as the hinge stiffens).
    target : float
        In the units of ``measure``.
    bracket : (float, float)
        ``0 < lo < hi`` [-]; ``measure - target`` must change sign between them.
    rtol : float
        Relative tolerance on the stiffness (the bracket's width in log).
    ftol : float
        Tolerance on ``measure - target``.
    **solve
        Passed to :class:`PrescribedPeriodic` (e.g. ``n_wingbeats``) when ``model`` is a Model.

    Raises
    ------
    ValueError
        When an orbit fails or the bracket does not hold the target (the message gives the
        measures at its ends).
    """
    if name not in PARAM_NAMES[:3]:
        raise ValueError(f"name must be one of k_s, k_r, k_d, got {name!r}")
    lo, hi = (float(v) for v in bracket)
    if not 0 < lo < hi:
        raise ValueError(f"bracket must satisfy 0 < lo < hi, got {bracket!r}")

    orbits = model if isinstance(model, PrescribedPeriodic) else PrescribedPeriodic(model, **solve)

    def g(log_k):
        p = dict(params, **{name: math.exp(log_k)})
        orbit = orbits.solve(**p)
        if not orbit.success:
            raise ValueError(f"calibrating {name}: the orbit at {name} = {math.exp(log_k):.6g} failed ({orbit.status})")
        return measure(orbit) - target, orbit

    a, b = math.log(lo), math.log(hi)
    (fa, _), (fb, ob) = g(a), g(b)
    if fa * fb > 0:
        raise ValueError(f"the target {target:g} is not between the measures {fa + target:.6g} ({name} = {lo:g}) and "
                         f"{fb + target:.6g} ({name} = {hi:g}); widen the bracket")
    for _ in range(max_iter):
        if abs(fb) <= ftol or abs(b - a) < rtol:
            return math.exp(b), ob
        c = b - fb * (b - a) / (fb - fa)
        fc, oc = g(c)
        if fc * fb < 0:
            a, fa = b, fb
        else:
            fa = fa / 2  # Illinois: the end kept twice counts half, so the bracket shrinks from both sides
        b, fb, ob = c, fc, oc
    raise ValueError(f"calibrating {name}: no convergence in {max_iter} orbits (bracket now {math.exp(min(a, b)):.6g}.."
                     f"{math.exp(max(a, b)):.6g})")
