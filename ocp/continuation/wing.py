"""Branches of periodic wingbeats of a ``dynamics.Model`` in one of its parameters.

:class:`WingContinuation` sets up :class:`ocp.continuation.periodic.PeriodicOrbitSystem` on
``model.rhs`` (period one wingbeat; the passive states continued, a prescribed angle held on
its series), finds the start (a CVODES transient from rest followed by Newton on the period
map, or a periodic solve's orbit, ``ocp.periodic.problem.PeriodicResult``), and measures every
orbit of the branch by a separate CVODES re-integration over one wingbeat
(``ocp.periodic.floquet.OnePeriod.check`` on ``model.ode``, whose quadratures are the cycle
means of lift and input power): its periodicity residual, L and PL as
``ocp.simulate.shooting.Simulator`` and ``ocp.periodic.problem`` define them
(:class:`ocp.analysis.Analysis`), the amplitudes, and whether it stays inside
``ocp.simulate.shooting.MOTION_RANGE``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dynamics import Model
from ocp.analysis import Analysis
from ocp.continuation.curves import SYMMETRY_TOL, CurveOptions, CurveSystem, follow_curve
from ocp.continuation.follow import FollowOptions, follow
from ocp.continuation.periodic import PeriodicOrbitSystem
from ocp.continuation.records import Bifurcation, Branch, Curve
from ocp.fourier import fit_fourier
from ocp.periodic.floquet import OnePeriod
from ocp.simulate.shooting import ShootingOptions, Simulator, amplitude, outside_range
from ocp.status import Outcome, Status

ANGLES = (("stroke", 0, "phi"), ("deviation", 1, "theta"), ("rotation", 2, "psi"))
"""Measured angles: (name in the amplitude columns, state row, Fourier name)."""


@dataclass(frozen=True)
class Start:
    """The first orbit of a branch.

    Attributes
    ----------
    x0 : ndarray (6,)
        Its state at t = 0.
    outcome : ocp.status.Outcome
        OK when Newton on the period map converged from the guess.
    note : str
        Where the guess came from and how far Newton moved it.
    """

    x0: np.ndarray
    outcome: Outcome
    note: str


def half_period_symmetry(model: Model, params, samples: int = 8, tol: float = 1e-9, seed: int = 0):
    """``S`` with ``f(S x, t + 1/2) = S f(x, t)`` for the model's rhs at ``params``, or None.

    Candidates are the sign changes of the angles applied to their rates alike
    (``S = diag(s, s)``, ``s`` in {-1, 1}^3 but all +1), checked at ``samples`` random states and
    times (``tol`` relative). The fruit fly's wing has ``s = (-1, 1, -1)``: stroke and rotation
    change sign with the drive, deviation does not.
    """
    import itertools

    rng = np.random.default_rng(seed)
    p = np.asarray(params, float)
    n = model.rhs.size1_in(0)
    if n % 2:
        return None
    xs = rng.normal(scale=0.5, size=(samples, n))
    ts = rng.uniform(0.0, 1.0, samples)
    f = [np.array(model.rhs(x, t, p)).ravel() for x, t in zip(xs, ts)]
    for signs in itertools.product((1.0, -1.0), repeat=n // 2):
        if all(v == 1.0 for v in signs):
            continue
        S = np.diag(list(signs) * 2)
        if all(np.allclose(np.array(model.rhs(S @ x, t + 0.5, p)).ravel(), S @ fx, rtol=tol, atol=tol)
               for x, t, fx in zip(xs, ts, f)):
            return S
    return None


def auto_log(lo: float, hi: float) -> bool:
    """Continue in log when the range is positive and spans a factor of 10 or more."""
    return lo > 0 and hi > 0 and max(lo, hi) / min(lo, hi) >= 10


class WingContinuation:
    """Branches of the model's periodic wingbeats in ``parameter``, the other parameters fixed.

    Parameters
    ----------
    model : dynamics.Model
    parameter : str
        One of ``model.param_names`` (k_s, k_r, k_d, C_in, then the symbolic morphology fields).
    params : dict
        Every entry of ``model.param_names`` (the continued one's value is only a default).
    log_parameter : bool
        Continue in ``log(parameter)`` (:func:`auto_log` decides for a study).
    analysis : ocp.analysis.Analysis, optional
        How L, PL and the amplitudes are measured (default ``Analysis()``).
    rtol : float
        CVODES tolerance of the continuation and of the re-integration check.
    n_grid : int
        Output intervals of the check over one wingbeat (amplitudes).
    intervals : int
        Shooting intervals of the continuation (:class:`ocp.continuation.periodic.PeriodicOrbitSystem`).
    """

    def __init__(self, model: Model, parameter: str, params: dict, *, log_parameter: bool = False,
                 analysis: Analysis | None = None, rtol: float = 1e-10, n_grid: int = 200, intervals: int = 1):
        names = tuple(model.param_names)
        if parameter not in names:
            raise ValueError(f"unknown parameter {parameter!r}; the model's parameters are {', '.join(names)}")
        missing = [n for n in names if n not in params]
        if missing:
            raise ValueError(f"params lacks {', '.join(missing)}")
        self.model, self.parameter, self.names = model, parameter, names
        self.analysis = analysis or Analysis()
        self.params = {n: float(params[n]) for n in names}
        p = np.array([self.params[n] for n in names])
        self.system = PeriodicOrbitSystem(model.rhs, p, names.index(parameter), 1.0, states=model.passive_states,
                                          x_fixed=model.rest_state(), log_parameter=log_parameter,
                                          rtol=rtol, atol=rtol, name=parameter, intervals=intervals)
        self.checker = OnePeriod(model.ode, 1.0, n_grid=n_grid, rtol=rtol, atol=rtol)

    def p(self, value: float) -> np.ndarray:
        """The parameter vector with ``parameter = value``."""
        return self.system.params(self.system.coordinate(value))

    # --- the start ------------------------------------------------------------------------
    def start_from_rest(self, value: float, wingbeats: int = 40) -> Start:
        """A transient of ``wingbeats`` from rest (``ocp.simulate.shooting.Simulator``), then Newton
        on the period map from its last state at a whole wingbeat."""
        if self.model.symbolic:
            raise ValueError("start_from_rest integrates the four coefficients' model; this one has symbolic "
                             "morphology fields: start from a periodic result (start_from_state)")
        sim = Simulator(self.model, ShootingOptions(n_wingbeats=int(wingbeats), n_average=1,
                                                    analysis=self.analysis))
        pv = self.p(value)
        res = sim.run(*pv[:4])
        if not res.in_range:
            return Start(self.model.rest_state(), Outcome(Status.FAILED, f"the transient from rest: {res.status}"),
                         "transient from rest")
        return self.start_from_state(res.x[:, -1], value, f"the last state of a {wingbeats}-wingbeat transient from rest")

    def start_from_state(self, x0, value: float, origin: str = "a given state") -> Start:
        """Newton on the period map at ``value`` from the full state ``x0`` at t = 0 (e.g. a
        periodic solve's ``PeriodicResult.x0``)."""
        s = self.system
        x0 = np.asarray(x0, float).ravel()
        try:
            guess = s.unknowns(x0, s.coordinate(value))
        except RuntimeError as err:
            reason = str(err).strip().splitlines()[-1] if str(err).strip() else type(err).__name__
            return Start(x0, Outcome(Status.FAILED, f"CVODES failed from the guess: {reason}"), f"Newton from {origin}")
        u, outcome, it = s.newton(guess, s.coordinate(value))
        moved = float(np.max(np.abs(u - guess)))
        return Start(s.full_state(u), outcome, f"Newton from {origin}: {it} steps, moved {moved:.2g}")

    # --- measures -------------------------------------------------------------------------
    def measure(self, x0, p) -> dict:
        """L, PL, amplitudes [deg], periodicity residual of a separate CVODES re-integration, status."""
        chk = self.checker.check(x0, p)
        nan = math.nan
        out = {"L": nan, "PL": nan, "mean_lift": nan, "mean_power": nan,
               **{f"{a}_amp_deg": nan for a, _, _ in ANGLES}, "check_residual": chk.residual, "status": chk.status}
        if chk.status != "ok":
            return out
        an = self.analysis
        weight = self.model.morphology.weight
        mean_lift, mean_power = float(chk.means[0]), float(chk.means[1])
        out.update(mean_lift=mean_lift, mean_power=mean_power, L=an.lift_wings * mean_lift / weight)
        if an.power_loading == "ratio_of_means":
            out["PL"] = mean_lift / mean_power if mean_power != 0 else nan
        else:  # the sampled cycle mean of lift / power, as the Simulator takes it
            o = self.model.outputs.map(chk.t.size)(chk.x, chk.t, p)
            lift, power = np.array(o[0]).ravel()[:-1], np.array(o[1]).ravel()[:-1]
            with np.errstate(divide="ignore", invalid="ignore"):
                out["PL"] = float(np.mean(lift / power))
        t, x = chk.t[:-1], chk.x[:, :-1]  # one whole wingbeat, end point excluded
        for name, row, fname in ANGLES:
            series = fit_fourier(t, x[row], 10, an.fourier_basis)
            out[f"{name}_amp_deg"] = math.degrees(amplitude(x[row], series, an.amplitude_definition))
        left = outside_range(chk.t, chk.x)
        if left:
            out["status"] = f"failed: left the model's range: {left[0]}"
        return out

    # --- the branch -----------------------------------------------------------------------
    def follow(self, start: Start, value0: float, value_end: float, options: FollowOptions | None = None,
               progress=None, value_from: float | None = None) -> Branch:
        """The branch from ``start`` (at ``value0``) to ``value_end``, and back to ``value_from`` when
        given (:func:`ocp.continuation.follow.follow`), each orbit measured by :meth:`measure`."""
        return follow(self.system, start.x0, value0, value_end, options, measure=self.measure, progress=progress,
                      value_from=value_from)

    # --- two-parameter curves ---------------------------------------------------------------
    def curve(self, bifurcation: Bifurcation, second: str, box, options: CurveOptions | None = None, *,
              log_second: bool | None = None, weight: float = 1.0, fd: str = "forward", progress=None) -> Curve:
        """The curve of ``bifurcation`` (located on a branch of this continuation) in
        ``(parameter, second)`` over ``box = ((lo, hi) of parameter, (lo, hi) of second)``
        (:func:`ocp.continuation.curves.follow_curve`), every point measured by :meth:`measure`.

        The first parameter keeps this continuation's log or linear coordinate; ``second`` is
        continued in log when ``log_second`` (default: :func:`auto_log` of its range). A
        branch point is continued on the half-period map (:func:`half_period_symmetry`; refused
        with ValueError when the model has none), and so is a fold or torus of a symmetric orbit
        (``x(1/2) = S x(0)`` to ``ocp.continuation.curves.SYMMETRY_TOL``): there the full
        period map's defining system is singular where the curve crosses a pitchfork's. The
        curve's orbits are shot over this continuation's intervals."""
        if second not in self.names or second == self.parameter:
            raise ValueError(f"second must be another of the model's parameters ({', '.join(self.names)}), "
                             f"got {second!r}")
        if log_second is None:
            log_second = auto_log(*box[1])
        kind = bifurcation.kind
        symmetry = None
        if kind != "period_doubling":
            symmetry = half_period_symmetry(self.model, self.system.p)
            if symmetry is None and kind == "branch_point":
                raise ValueError("a branch-point curve needs a half-period symmetry, and this model has none")
        indices = (self.names.index(self.parameter), self.names.index(second))
        values = (bifurcation.parameter, self.params[second])

        def system_with(S):
            return CurveSystem(self.model.rhs, self.system.p, indices, kind, 1.0, states=self.model.passive_states,
                               x_fixed=self.model.rest_state(), log=(self.system.log_parameter, bool(log_second)),
                               weight=weight, symmetry=S, rtol=self.system.rtol, atol=self.system.atol,
                               names=(self.parameter, second), fd=fd, intervals=self.system.intervals)

        system = system_with(symmetry)
        if symmetry is not None and kind != "branch_point":
            # a fold or torus of a symmetric orbit on the half-period map (regular where its curve
            # crosses a pitchfork's); of an asymmetric one on the full period map
            try:
                symmetric = system.residual_of_map(bifurcation.point.x0, values) <= SYMMETRY_TOL
            except RuntimeError:
                symmetric = False
            if not symmetric:
                system = system_with(None)
        return follow_curve(system, bifurcation.point.x0, values, box, options, measure=self.measure,
                            progress=progress, critical=bifurcation.critical)
