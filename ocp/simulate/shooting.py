"""Shooting from rest: CVODES (ODE) or IDAS (DAE with algebraic accelerations).

The integrator is built once per model and options, with the coefficients as parameters,
and reused for every case (:class:`Simulator`). Cycle means come from quadratures of lift
and power, exact to the integrator's tolerance; dense output is sampled on a uniform grid.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace

import casadi as ca
import numpy as np

from dynamics import Model, build_model
from dynamics.equations import PARAM_NAMES

from ocp.analysis import Analysis, coerce
from ocp.interrupt import reraise_interrupt
from ocp.fourier import FourierSeries, fit_fourier
from ocp.status import Outcome, Status, finite_outcome

INTEGRATORS = ("cvodes", "idas")
MOTION_RANGE = {"stroke": (0, math.pi), "deviation": (1, math.pi / 2), "rotation": (2, math.pi)}
"""Where the model describes a flapping wing: angle -> (state index, largest |angle| [rad]).

|phi| <= 180 deg, |theta| <= 90 deg, |psi| <= 180 deg. Beyond them the Euler angles stop
describing a flapping wing: a stroke past +-180 deg is a wing spinning round the body
(at C_in = 1e6 the stroke reaches tens of turns and L turns large and negative), a
deviation past +-90 deg passes the gimbal pole of the sequence, a rotation past +-180 deg
turns the wing over; the quasi-steady aerodynamics were fitted for none of these. A
motion whose averaged wingbeats leave the range, or a transient whose state becomes
non-finite, is a failed case (:meth:`Simulator.run`), whatever its cycle means. The range is
checked on the averaged wingbeats, the motion the reported numbers describe: the start from
rest may overshoot briefly (R3 of the paper-implied reading reaches 180.2 deg of stroke half
a wingbeat in, then settles to +-113 deg)."""


@dataclass(frozen=True)
class ShootingOptions:
    """How a transient is integrated and analysed.

    Attributes
    ----------
    integrator : {"cvodes", "idas"}
    n_wingbeats : int
        Wingbeats integrated (paper: 40).
    n_average : int
        Last wingbeats averaged (paper: 10).
    samples_per_wingbeat : int
        Dense-output points per wingbeat.
    rtol, atol : float
        Integrator tolerances.
    n_harmonics : int
        Harmonics of the Fourier fits (10: the deviation of R3 rings at its natural frequency,
        about 6 per wingbeat, which 5 harmonics leave as a 13 % residual).
    max_num_steps : int
        Integrator step limit per output interval.
    analysis : ocp.analysis.Analysis
        How L, PL, the amplitudes and the Fourier fits are measured (default ``Analysis()``).
    """

    integrator: str = "cvodes"
    n_wingbeats: int = 40
    n_average: int = 10
    samples_per_wingbeat: int = 100
    rtol: float = 1e-8
    atol: float = 1e-8
    n_harmonics: int = 10
    max_num_steps: int = 100000
    analysis: Analysis = field(default_factory=Analysis)

    def __post_init__(self):
        object.__setattr__(self, "analysis", coerce(self.analysis, "ShootingOptions"))
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {INTEGRATORS}, got {self.integrator!r}")
        for name in ("n_wingbeats", "n_average", "samples_per_wingbeat", "n_harmonics", "max_num_steps"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and v >= 1):
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if self.n_average > self.n_wingbeats:
            raise ValueError(f"n_average ({self.n_average}) must not exceed n_wingbeats ({self.n_wingbeats})")
        for name in ("rtol", "atol"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive finite number, got {v!r}")

    def as_dict(self) -> dict:
        return asdict(self)


def check_params(k_s, k_r, k_d, C_in) -> np.ndarray:
    """Validate the four coefficients; returns ``p = [k_s, k_r, k_d, C_in]``.

    Raises ValueError naming the offending argument when one is negative or not finite.
    """
    out = []
    for name, v in (("k_s", k_s), ("k_r", k_r), ("k_d", k_d), ("C_in", C_in)):
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a number, got {v!r}") from None
        if not math.isfinite(v) or v < 0:
            raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        out.append(v)
    return np.array(out)


@dataclass
class SimulationResult:
    """A transient and its cycle means. Check ``success`` before using the numbers.

    Attributes
    ----------
    params : dict
        k_s, k_r, k_d, C_in.
    status : str
        "ok" (the motion stayed inside :data:`MOTION_RANGE` and every number below is finite);
        "failed: <integrator message>"; "failed: left the model's range: <angle> <extreme> deg"
        (or "non-finite state") when the motion left :data:`MOTION_RANGE`; or "failed: <names>
        is not finite" when a cycle mean, amplitude or fit is not a number (at C_in = 0:
        "failed: PL is not finite (no input power at C_in = 0)").
    in_range : bool
        The transient was integrated, finite, and inside :data:`MOTION_RANGE` over the averaged
        wingbeats: ``t`` and ``x`` describe a flapping wing even when a number derived from
        them is undefined (PL of an undriven wing), e.g. as the guess of a periodic solve.
    t : ndarray (N,)
        Output grid [wingbeats], from the start.
    x : ndarray (6, N)
        States on the grid (phi, theta, psi [rad], rates [rad per wingbeat]).
    L : float
        Lift-to-weight ratio of the averaged wingbeats (Analysis.lift_wings wings).
    PL : float
        Power loading [s/m] (Analysis.power_loading).
    mean_lift, mean_power, mean_aero_power : float
        Cycle means of the simulated wing's lift [N], input power [W], aerodynamic power [W].
    stroke_amp, rotation_amp, deviation_amp : float
        Amplitudes [rad] by Analysis.amplitude_definition.
    deviation_min, deviation_max : float
        Extremes of theta over the averaged wingbeats [rad].
    fourier : dict of FourierSeries
        Fits of phi, psi, theta over the averaged wingbeats.
    integrator : str
        The scheme that integrated it: "cvodes", "idas" or, for ``ocp.simulate.rk4.SweepSimulator``,
        "rk4".
    """

    params: dict
    status: str
    message: str = ""
    in_range: bool = False
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    x: np.ndarray = field(default_factory=lambda: np.zeros((6, 0)))
    L: float = math.nan
    PL: float = math.nan
    mean_lift: float = math.nan
    mean_power: float = math.nan
    mean_aero_power: float = math.nan
    stroke_amp: float = math.nan
    rotation_amp: float = math.nan
    deviation_amp: float = math.nan
    deviation_min: float = math.nan
    deviation_max: float = math.nan
    fourier: dict = field(default_factory=dict)
    wall_time: float = math.nan
    integrator: str = ""
    stats: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.status == "ok"

    def last_cycles(self, n: int = 1):
        """``(t, x)`` of the last ``n`` wingbeats (t from the start)."""
        t_end = self.t[-1]
        mask = self.t >= t_end - n - 1e-9
        return self.t[mask], self.x[:, mask]

    def summary(self) -> dict:
        """Flat dict of scalars for tables (angles in degrees)."""
        d = dict(self.params)
        d.update(L=self.L, PL=self.PL,
                 stroke_amp_deg=math.degrees(self.stroke_amp), rotation_amp_deg=math.degrees(self.rotation_amp),
                 deviation_amp_deg=math.degrees(self.deviation_amp),
                 deviation_min_deg=math.degrees(self.deviation_min),
                 deviation_max_deg=math.degrees(self.deviation_max), status=self.status)
        return d


class Simulator:
    """A shooting integrator built once for a model, reused for any coefficients.

    Parameters
    ----------
    model : dynamics.Model, optional
        Defaults to ``build_model()``.
    options : ShootingOptions, optional
    """

    def __init__(self, model: Model | None = None, options: ShootingOptions | None = None):
        self.model = model or build_model()
        self.options = options or ShootingOptions()
        o = self.options
        self.scheme_name = o.integrator  # what results record as their integrator
        n = o.n_wingbeats * o.samples_per_wingbeat
        self.t = np.linspace(0.0, o.n_wingbeats, n + 1)
        self._integrator = self._build_integrator()
        self._outputs_map = self.model.outputs.map(len(self.t))

    def _build_integrator(self, **extra_options) -> ca.Function:
        """The transient ``(x0, p[, z0]) -> (xf, qf)`` on ``self.t[1:]``, built once.

        Subclasses with another scheme (e.g. :class:`ocp.simulate.rk4.SweepSimulator`) override it;
        ``extra_options`` go to ``casadi.integrator`` (e.g. ``linear_multistep_method``).
        """
        o = self.options
        opts = dict(abstol=o.atol, reltol=o.rtol, max_num_steps=o.max_num_steps, **extra_options)
        dae = self.model.ode if o.integrator == "cvodes" else self.model.dae
        return ca.integrator("shoot", o.integrator, dae, 0.0, self.t[1:], opts)

    def run(self, k_s, k_r, k_d, C_in, x0=None) -> SimulationResult:
        """Integrate from ``x0`` (default: rest, wing vertical at mid-stroke; a prescribed angle
        starts on its series, ``Model.rest_state``).

        Returns a :class:`SimulationResult`; an integrator failure, a motion outside
        :data:`MOTION_RANGE` or a number that is not finite is reported in its ``status``, never
        raised. Bad coefficients raise ValueError. C_in = 0 is a valid undriven wing (or one
        whose motion is prescribed): its transient is returned, with status "failed: PL is not
        finite (no input power at C_in = 0)", as no input power means no power loading.
        """
        p = check_params(k_s, k_r, k_d, C_in)
        params = dict(zip(PARAM_NAMES, p.tolist()))
        # from rest: passive angles at rest, prescribed ones on their series (Model.rest_state)
        x0 = self.model.rest_state() if x0 is None else np.asarray(x0, dtype=float).ravel()
        if x0.shape != (6,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"x0 must be 6 finite numbers (phi, theta, psi, dphi, dtheta, dpsi), got {x0.tolist()}")
        o = self.options
        tic = time.perf_counter()
        try:
            args = dict(x0=x0, p=p)
            if o.integrator == "idas":
                args["z0"] = np.zeros(3)
            with reraise_interrupt():  # Ctrl-C in CVODES: not an integrator failure
                sol = self._integrator(**args)
        except RuntimeError as err:
            msg = str(err).strip().splitlines()[-1] if str(err).strip() else "integrator error"
            return SimulationResult(params, f"failed: {msg}", message=str(err),
                                    wall_time=time.perf_counter() - tic, integrator=self.scheme_name)
        wall = time.perf_counter() - tic
        x = np.hstack([x0[:, None], np.array(sol["xf"])])
        quad = np.hstack([np.zeros((3, 1)), np.array(sol["qf"])])
        stats = {k: v for k, v in self._integrator.stats().items() if isinstance(v, (int, float, bool, str))}
        res = SimulationResult(params, "ok", t=self.t, x=x, wall_time=wall, integrator=self.scheme_name, stats=stats)
        i0 = (o.n_wingbeats - o.n_average) * o.samples_per_wingbeat
        left = outside_range(self.t, x, i0)
        if left:
            res.message = left[1]
        else:
            res.in_range = True
            self._analyse(res, p, quad)
        res.status = str(self._outcome(res, left))
        return res

    @staticmethod
    def _outcome(res: SimulationResult, left: tuple[str, str] | None) -> Outcome:
        """OK only for a motion inside the model's range (``left``: what :func:`outside_range` said)
        whose every reported number is finite (:func:`motion_outcome`)."""
        numbers = {name: getattr(res, name) for name in (
            "L", "PL", "mean_lift", "mean_power", "mean_aero_power", "stroke_amp", "rotation_amp",
            "deviation_amp", "deviation_min", "deviation_max")}
        for name, series in res.fourier.items():
            numbers[f"Fourier fit of {name}"] = np.r_[series.constant, series.amplitudes, series.phases]
        return motion_outcome(left, numbers, undefined_pl_reason(res.PL, res.mean_power, res.params["C_in"]))

    def _cycle_means(self, res: SimulationResult, q_end, q_start):
        """Set the cycle means of ``res``, L and (``power_loading="ratio_of_means"``) PL from the
        quadratures of lift [N wingbeats], input and aerodynamic power [W wingbeats] (3,) at the
        end and at the start of the averaged wingbeats."""
        o, an = self.options, self.options.analysis
        means = (q_end - q_start) / o.n_average
        res.mean_lift, res.mean_power, res.mean_aero_power = (float(v) for v in means)
        res.L = an.lift_wings * res.mean_lift / self.model.morphology.weight
        if an.power_loading == "ratio_of_means":
            res.PL = res.mean_lift / res.mean_power if res.mean_power != 0 else math.nan

    def _analyse(self, res: SimulationResult, p, quad):
        o = self.options
        an = o.analysis
        spw = o.samples_per_wingbeat
        i0 = (o.n_wingbeats - o.n_average) * spw
        self._cycle_means(res, quad[:, -1], quad[:, i0])
        if an.power_loading != "ratio_of_means":
            out = self._outputs_map(res.x, self.t, p)
            lift, power = np.array(out[0]).ravel()[i0:-1], np.array(out[1]).ravel()[i0:-1]
            with np.errstate(divide="ignore", invalid="ignore"):
                res.PL = float(np.mean(lift / power))
        tt, xx = self.t[i0:-1], res.x[:, i0:-1]  # whole wingbeats, end point excluded
        res.fourier = {name: fit_fourier(tt, xx[i], o.n_harmonics, an.fourier_basis)
                       for name, i in (("phi", 0), ("psi", 2), ("theta", 1))}
        res.deviation_min, res.deviation_max = float(xx[1].min()), float(xx[1].max())
        for attr, name, i in (("stroke_amp", "phi", 0), ("rotation_amp", "psi", 2), ("deviation_amp", "theta", 1)):
            setattr(res, attr, amplitude(xx[i], res.fourier[name], an.amplitude_definition))

    def dense_outputs(self, res: SimulationResult) -> dict:
        """Lift [N], power [W], alpha [rad] and the other model outputs on the result's grid."""
        p = [res.params[k] for k in PARAM_NAMES]
        out = self._outputs_map(res.x, res.t, p)
        names = self.model.outputs.name_out()
        return {n: np.array(v).squeeze() for n, v in zip(names, out)}


def undefined_pl_reason(PL: float, input_power: float, C_in: float | None = None) -> str:
    """Why PL is undefined, as the reason ``ocp.status.finite_outcome`` adds: "no input power"
    ("... at C_in = 0" when the drive is off) where PL is not finite because the mean input
    power [W] is 0; "" otherwise."""
    if math.isfinite(PL) or input_power != 0:
        return ""
    return "no input power at C_in = 0" if C_in == 0 else "no input power"


def outside_range(t, x, start: int = 0) -> tuple[str, str] | None:
    """Where the transient ``x`` (6, N) on ``t`` [wingbeats] leaves the model, or None.

    Parameters
    ----------
    t : ndarray (N,)
    x : ndarray (6, N)
    start : int
        First sample whose angles are held to :data:`MOTION_RANGE` (the averaged
        wingbeats); every sample must be finite.

    Returns
    -------
    (str, str) or None
        A short reason ("stroke 462 deg": the angle's extreme, or "non-finite state") and a
        longer message saying when, and what the range is.
    """
    bad = ~np.all(np.isfinite(x), axis=0)
    if bad.any():
        i = int(np.argmax(bad))
        return "non-finite state", f"the state is not finite from wingbeat {t[i]:.4g} on"
    for name, (row, limit) in MOTION_RANGE.items():
        angle = np.abs(x[row, start:])
        if angle.size and angle.max() > limit:
            i = start + int(np.argmax(angle))
            return range_reason(name, x[row, i], f"at wingbeat {t[i]:.4g}")
    return None


def range_reason(name: str, angle: float, when: str) -> tuple[str, str]:
    """:func:`outside_range`'s answer for the angle ``name`` of :data:`MOTION_RANGE` reaching
    ``angle`` [rad] beyond its limit ``when`` ("at wingbeat 31.2", "over the averaged wingbeats")."""
    deg = math.degrees(float(angle))
    limit = MOTION_RANGE[name][1]
    return (f"{name} {deg:.0f} deg",
            f"{name} reaches {deg:.1f} deg {when}, beyond +-{math.degrees(limit):.0f} deg "
            "(ocp.simulate.shooting.MOTION_RANGE): the Euler angles no longer describe a flapping wing")


def motion_outcome(left: tuple[str, str] | None, numbers, why: str = "", *,
                   what: str = "left the model's range") -> Outcome:
    """The verdict on a motion and the numbers a result reports of it.

    Parameters
    ----------
    left : (str, str) or None
        What :func:`outside_range` (or :func:`range_reason`) said of the motion; None when it
        stayed inside :data:`MOTION_RANGE` or there is no motion to hold to it.
    numbers : mapping of str to float or array
        What the result reports, by name (``ocp.status.finite_outcome``); not read when the
        motion left the range.
    why : str
        What made the numbers undefined, when known (:func:`undefined_pl_reason`).
    what : str
        How the reason of a motion outside the range starts.

    Returns
    -------
    ocp.status.Outcome
        FAILED ``"<what>: <left[0]>"`` (``failed: left the model's range: stroke 251 deg``)
        when the motion left the range, else ``finite_outcome(numbers, why)``: OK only when
        every number is finite.
    """
    if left:
        return Outcome(Status.FAILED, f"{what}: {left[0]}")
    return finite_outcome(numbers, why)


def amplitude(samples, series: FourierSeries, definition: str) -> float:
    """Amplitude [rad] of one angle: half peak-to-peak, or the first Fourier amplitude."""
    if definition == "half_peak_to_peak":
        return float(0.5 * (np.max(samples) - np.min(samples)))
    return float(series.amplitudes[0])


def simulate(k_s, k_r, k_d, C_in, *, x0=None, model: Model | None = None,
             options: ShootingOptions | None = None, **option_fields) -> SimulationResult:
    """One transient from rest (or ``x0``): builds a :class:`Simulator` and runs it.

    For many cases build a :class:`Simulator` once and call ``run``. Keyword options
    (``integrator="idas"``, ``n_wingbeats=40``, ...) override fields of ``options``.
    """
    check_params(k_s, k_r, k_d, C_in)
    opts = options or ShootingOptions()
    if option_fields:
        unknown = set(option_fields) - set(ShootingOptions.__dataclass_fields__)
        if unknown:
            raise TypeError(f"unknown simulate option(s) {sorted(unknown)}; see ShootingOptions")
        opts = replace(opts, **option_fields)
    return Simulator(model, opts).run(k_s, k_r, k_d, C_in, x0=x0)
