"""Fast transients for maps: a fixed-step classical Runge-Kutta (RK4) of the model's ODE and
quadratures, one step per output sample, evaluated as one CasADi ``mapaccum`` over the whole
transient and compiled to C when a C compiler is found (:class:`SweepSimulator`).

It has no error control: its accuracy is checked against CVODES at tight tolerance by the
tests and by ``benchmarks/bench_sweep.py``. ``SweepOptions(scheme="cvodes")`` (with BDF or
Adams) is the error-controlled alternative through the same interface.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import threading
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import casadi as ca
import numpy as np

from dynamics import Model
from ocp.interrupt import reraise_interrupt
from ocp.simulate.shooting import (MOTION_RANGE, PARAM_NAMES, ShootingOptions, SimulationResult, Simulator,
                                   check_params, range_reason)

SCHEMES = ("rk4", "cvodes", "idas")
COMPILE = ("auto", "always", "never")
N_SUMMARY = 16
"""Numbers the batched path reads of one transient (:func:`_read_summary`)."""
UNREAD = "failed: not read from the batch (rerun=False)"
"""Status of a case :meth:`SweepSimulator.run_many` could not read and did not rerun."""



@dataclass(frozen=True)
class SweepOptions:
    """How each case of a sweep is integrated.

    Attributes
    ----------
    scheme : {"rk4", "cvodes", "idas"}
        "rk4": fixed-step classical Runge-Kutta, ``steps_per_sample`` steps per output
        sample, no error control (checked against CVODES by the benchmark and tests).
        "cvodes"/"idas": the error-controlled SUNDIALS integrators of ocp.simulate.shooting.
    steps_per_sample : int
        RK4 steps per output sample (step = 1 / (samples_per_wingbeat * steps_per_sample)
        wingbeats).
    compile : {"auto", "always", "never"}
        RK4 only: generate C and compile it with ``cc`` ("auto": when a compiler is found,
        else CasADi's virtual machine; "always": fail without one).
    linear_multistep_method : {"bdf", "adams"}
        CVODES only. Adams suits this non-stiff system better than BDF.
    nonlinear_solver_iteration : {"newton", "functional"}
        CVODES only. "functional" (fixed point) needs no Jacobian.
    shooting : ShootingOptions
        Wingbeats, averaging, output samples, tolerances (rtol/atol: CVODES/IDAS only).
        Its ``integrator`` field is ignored: ``scheme`` decides.
    cache_dir : str, optional
        Where compiled RK4 libraries are kept, keyed by a hash of their C source (default
        ``<tempdir>/wingbeat-sweep-<uid>``), so workers and later runs compile once.
    """

    scheme: str = "rk4"
    steps_per_sample: int = 1
    compile: str = "auto"
    linear_multistep_method: str = "bdf"
    nonlinear_solver_iteration: str = "newton"
    shooting: ShootingOptions = field(default_factory=ShootingOptions)
    cache_dir: str | None = None

    def __post_init__(self):
        if self.scheme not in SCHEMES:
            raise ValueError(f"scheme must be one of {SCHEMES}, got {self.scheme!r}")
        if self.compile not in COMPILE:
            raise ValueError(f"compile must be one of {COMPILE}, got {self.compile!r}")
        if self.linear_multistep_method not in ("bdf", "adams"):
            raise ValueError(f"linear_multistep_method must be 'bdf' or 'adams', got {self.linear_multistep_method!r}")
        if self.nonlinear_solver_iteration not in ("newton", "functional"):
            raise ValueError("nonlinear_solver_iteration must be 'newton' or 'functional', "
                             f"got {self.nonlinear_solver_iteration!r}")
        if self.scheme == "idas" and (self.linear_multistep_method, self.nonlinear_solver_iteration) != ("bdf", "newton"):
            raise ValueError("IDAS is BDF with Newton only; use scheme='cvodes' for Adams or functional iteration")
        v = self.steps_per_sample
        if not (isinstance(v, (int, np.integer)) and v >= 1):
            raise ValueError(f"steps_per_sample must be a positive integer, got {v!r}")
        if not isinstance(self.shooting, ShootingOptions):
            raise TypeError(f"shooting must be a ShootingOptions, got {type(self.shooting).__name__}")

    def as_dict(self) -> dict:
        return asdict(self)

    @property
    def step(self) -> float:
        """RK4 step [wingbeats]."""
        return 1.0 / (self.shooting.samples_per_wingbeat * self.steps_per_sample)


class SweepSimulator(Simulator):
    """A :class:`ocp.Simulator` whose integrator follows :class:`SweepOptions`.

    Same ``run(k_s, k_r, k_d, C_in)`` and :class:`SimulationResult` as the parent (the
    analysis of cycle means, amplitudes and Fourier fits is the parent's); only the
    transient's integrator differs. Built once, reused for every case.

    Attributes
    ----------
    compiled : bool
        Whether the RK4 scheme runs as compiled C.
    """

    def __init__(self, model: Model | None = None, options: SweepOptions | None = None):
        self.sweep_options = o = options or SweepOptions()
        self.compiled = False
        self._summary = None  # run_many's per-case summary Function, built on first use
        self._batch_fns = {}  # and its map over a block of each size
        integrator = "idas" if o.scheme == "idas" else "cvodes"
        super().__init__(model, replace(o.shooting, integrator=integrator))
        self.scheme_name = o.scheme

    def _build_integrator(self) -> ca.Function:
        o = self.sweep_options
        if o.scheme == "rk4":
            function, self.compiled = _rk4_transient(self.model, o)
            return function
        if o.scheme == "cvodes":
            return super()._build_integrator(linear_multistep_method=o.linear_multistep_method,
                                             nonlinear_solver_iteration=o.nonlinear_solver_iteration)
        return super()._build_integrator()


    @property
    def batched(self) -> bool:
        """Whether :meth:`run_many` integrates a whole batch in one compiled call (RK4 with the
        half-peak-to-peak amplitudes and the ratio-of-means PL); otherwise it runs case by case."""
        an = self.options.analysis
        return (self.sweep_options.scheme == "rk4" and an.amplitude_definition == "half_peak_to_peak"
                and an.power_loading == "ratio_of_means")

    def run_many(self, cases, batch: int = 50, *, rerun: bool = True) -> list[SimulationResult]:
        """Cycle means and amplitudes of many transients from rest, ``batch`` cases per call.

        Parameters
        ----------
        cases : sequence of (k_s, k_r, k_d, C_in)
        batch : int
            Most cases per compiled call.
        rerun : bool
            Where :attr:`batched` holds: rerun by :meth:`run` a case the batch cannot read (see
            below), for its status. False returns such a case failed with the status
            :data:`UNREAD` instead, for a caller that reruns every failed case by another
            integrator anyway. Either way the case fails: its summary is not finite (a sample, a
            quadrature, or short of overflow their sum) or an angle leaves the range.

        Returns
        -------
        list of SimulationResult, one per case, in order
            The numbers of :meth:`run` from rest (L, PL, means, amplitudes, deviation
            extremes, status) computed from the same RK4 samples by the same formulas. Where
            :attr:`batched` holds, the results carry no trajectory (``t``, ``x`` empty) and no
            Fourier fits, and the range check reads each angle's extremes over the averaged
            wingbeats (a failed case's message gives the extreme, not its time). A case
            whose samples are not all finite, or whose angle leaves the range by equal and
            opposite extremes (its sign needs the trajectory), is rerun by :meth:`run`, whose
            status is the reference (``rerun``). Bad coefficients raise ValueError before
            anything is integrated.
        """
        params = [check_params(*c) for c in cases]
        if not self.batched:
            return [self.run(*p) for p in params]
        if not isinstance(batch, (int, np.integer)) or batch < 1:
            raise ValueError(f"batch must be a positive integer, got {batch!r}")
        out = []
        for i in range(0, len(params), batch):
            block = params[i:i + batch]
            tic = time.perf_counter()
            rows = self._summaries(block)
            wall = (time.perf_counter() - tic) / len(block)
            out += [self._from_summary(p, r, wall, rerun) for p, r in zip(block, rows)]
        return out

    def _summaries(self, block: list) -> np.ndarray:
        """``(len(block), N_SUMMARY)`` summaries (:meth:`_summary_fn`) of the cases of ``block`` by one call."""
        n = len(block)
        if n not in self._batch_fns:  # one mapped function per block size (a sweep has one or two)
            self._batch_fns[n] = self._summary_fn().map(n)
        x0 = np.repeat(self.model.rest_state()[:, None], n, axis=1)
        with reraise_interrupt():
            res = self._batch_fns[n](x0, np.array(block).T)
        return np.array(res).T

    def _summary_fn(self) -> ca.Function:
        """``Function (x0[6], p[4]) -> s[N_SUMMARY]``: the transient and what a row reads of it
        (:func:`_read_summary`)."""
        if self._summary is None:
            o = self.options
            n = o.n_wingbeats * o.samples_per_wingbeat
            i0 = (o.n_wingbeats - o.n_average) * o.samples_per_wingbeat
            x0, p = ca.MX.sym("x0", 6), ca.MX.sym("p", 4)
            sol = self._integrator(x0=x0, p=p)
            x = ca.horzcat(x0, sol["xf"])  # samples 0..n, as Simulator.run's x
            q = ca.horzcat(ca.MX.zeros(3, 1), sol["qf"])
            win = x[0:3, i0:n]
            lo = ca.vertcat(*(ca.mmin(win[r, :]) for r in range(3)))
            hi = ca.vertcat(*(ca.mmax(win[r, :]) for r in range(3)))
            s = ca.vertcat(q[:, n], q[:, i0], lo, hi, x[0:3, n], ca.sum1(ca.sum2(x)))  # _read_summary's order
            self._summary = ca.Function("wb_rk4_summary", [x0, p], [s])
        return self._summary

    def _from_summary(self, p: np.ndarray, s: np.ndarray, wall: float, rerun: bool) -> SimulationResult:
        params = dict(zip(PARAM_NAMES, p.tolist()))

        def unread():  # the reference path says exactly what went wrong
            return self.run(*p) if rerun else SimulationResult(params, UNREAD, wall_time=wall, integrator="rk4")

        if not np.all(np.isfinite(s)):
            return unread()
        q_end, q_start, lo, hi, last = _read_summary(s)
        res = SimulationResult(params, "ok", wall_time=wall, integrator="rk4")
        left = None
        for name, (row, limit) in MOTION_RANGE.items():
            top, bottom = max(hi[row], last[row]), min(lo[row], last[row])
            if max(abs(top), abs(bottom)) > limit:
                if abs(top) == abs(bottom):
                    return unread()  # which comes first decides the sign
                left = range_reason(name, top if abs(top) > abs(bottom) else bottom, "over the averaged wingbeats")
                break
        if left:
            res.message = left[1]
        else:  # Simulator._analyse's formulas, on the same numbers
            res.in_range = True
            self._cycle_means(res, q_end, q_start)
            res.deviation_min, res.deviation_max = float(lo[1]), float(hi[1])
            res.stroke_amp, res.deviation_amp, res.rotation_amp = (float(0.5 * (hi[r] - lo[r])) for r in range(3))
        res.status = str(self._outcome(res, left))
        return res


def _read_summary(s: np.ndarray):
    """The parts of one summary ``s`` (N_SUMMARY,) of :meth:`SweepSimulator._summary_fn`, in its order:
    the quadratures (lift, power, aerodynamic power) at the end and at the start of the averaged
    wingbeats, the min and the max of phi, theta, psi [rad] over the averaged wingbeats without
    their end point, and the angles at the end point, (3,) each; after them (not returned) the sum
    of every state sample, finite exactly when, short of overflow, every sample is."""
    q_end, q_start, lo, hi, last = s[:N_SUMMARY - 1].reshape(5, 3)
    return q_end, q_start, lo, hi, last


def _rk4_transient(model: Model, o: SweepOptions):
    """``Function (x0[6], p[4]) -> (xf[6, N], qf[3, N])`` on the Simulator's output grid.

    Same interface as the CasADi integrator it replaces (states and accumulated
    quadratures at t = 1/spw, 2/spw, ..., n_wingbeats). Returns ``(function, compiled)``.
    """
    s = o.shooting
    n_out = s.n_wingbeats * s.samples_per_wingbeat
    h = o.step
    xs, ps, ts = ca.SX.sym("x", 6), ca.SX.sym("p", 4), ca.SX.sym("t")
    none = ca.SX(0, 1)

    def f(x, t):
        out = model.ode(t, x, none, ps, none)
        return out[0], out[2]

    k1, l1 = f(xs, ts)
    k2, l2 = f(xs + h / 2 * k1, ts + h / 2)
    k3, l3 = f(xs + h / 2 * k2, ts + h / 2)
    k4, l4 = f(xs + h * k3, ts + h)
    step = ca.Function("wb_rk4_step", [xs, ts, ps],
                       [xs + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), h / 6 * (l1 + 2 * l2 + 2 * l3 + l4)])
    # one output interval = steps_per_sample steps; t0 is its start time
    x, q, t0, p = ca.MX.sym("x", 6), ca.MX.sym("q", 3), ca.MX.sym("t0"), ca.MX.sym("p", 4)
    xi, qi = x, q
    for i in range(o.steps_per_sample):
        xi, dq = step(xi, t0 + i * h, p)
        qi = qi + dq
    interval = ca.Function("wb_rk4_interval", [x, q, t0, p], [xi, qi])
    acc = interval.mapaccum("wb_rk4_acc", n_out, [0, 1], [0, 1])
    x0, p0 = ca.MX.sym("x0", 6), ca.MX.sym("p", 4)
    t_starts = ca.DM(np.arange(n_out) / s.samples_per_wingbeat).T
    xf, qf = acc(x0, ca.DM.zeros(3), t_starts, p0)
    name = "wb_rk4_transient"
    fun = ca.Function(name, [x0, p0], [xf, qf], ["x0", "p"], ["xf", "qf"])
    if o.compile == "never":
        return fun, False
    try:
        return _compiled(fun, name, o.cache_dir), True
    except (OSError, RuntimeError, subprocess.SubprocessError) as err:
        if o.compile == "always":
            raise RuntimeError(f"compiling the RK4 scheme failed ({err}); install a C compiler "
                               "(cc) or use compile='auto'/'never'") from err
        return fun, False


def _compiled(fun: ca.Function, name: str, cache_dir: str | None) -> ca.Function:
    """Generate C for ``fun``, compile it once per source hash, and load it."""
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise OSError("no C compiler (cc/gcc) on PATH")
    cg = ca.CodeGenerator(f"{name}.c", dict(with_header=False))
    cg.add(fun)
    source = cg.dump()
    flags = ["-O2", "-fPIC", "-shared"]
    digest = hashlib.sha256((source + " ".join(flags) + cc).encode()).hexdigest()[:16]
    folder = Path(cache_dir) if cache_dir else Path(tempfile.gettempdir()) / f"wingbeat-sweep-{os.getuid()}"
    folder.mkdir(parents=True, exist_ok=True)
    lib = folder / f"{name}_{digest}.so"
    if not lib.exists():
        # unique scratch names, then an atomic rename: workers may compile at once
        tag = f"{os.getpid()}_{threading.get_ident()}"
        src, tmp = folder / f"{name}_{digest}_{tag}.c", folder / f"{name}_{digest}_{tag}.so"
        src.write_text(source)
        try:
            subprocess.run([cc, *flags, str(src), "-o", str(tmp), "-lm"], check=True,
                           capture_output=True, text=True, timeout=300)
            os.replace(tmp, lib)
        except subprocess.CalledProcessError as err:
            raise RuntimeError(f"{cc} failed: {err.stderr.strip()[:500]}") from None
        finally:
            src.unlink(missing_ok=True)
            tmp.unlink(missing_ok=True)
    return ca.external(name, str(lib))
