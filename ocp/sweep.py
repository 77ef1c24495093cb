"""Parameter sweeps of transients from rest: case grids, fast simulators, executors,
a resumable CSV and the region rule of the stiffness map (Section III, Figure 4).

A sweep is a list of cases ``(k_r, k_d, k_s, C_in)``, each a shooting transient whose
cycle means and amplitudes make one CSV row. Rows are appended and flushed as cases
finish, keyed by their exact parameter tuple, so a killed sweep restarted on the same file
computes only the missing cases. The model is sent to every worker (process, or thread of
a dask worker) as its ``dynamics.ModelSpec`` (conventions and morphology) and rebuilt there
by ``spec.build()`` (deterministic, so every worker integrates the same model); the
integrator is built once per worker with the coefficients as parameters.
``<stem>.model.json`` beside the CSV records that spec (``ModelSpec.to_dict()``), and a file
computed with another one is not resumed.

Speed: the default scheme is a fixed-step classical Runge-Kutta (RK4) of the model's ODE
and quadratures, one step per output sample, evaluated as one CasADi ``mapaccum`` over the
whole transient and compiled to C when a C compiler is found. It has no error control: its
accuracy is checked against CVODES at tight tolerance by the tests and by
``benchmarks/bench_sweep.py``. ``scheme="cvodes"`` (with BDF or Adams) is the error-
controlled alternative.
"""
from __future__ import annotations

import csv
import functools
import hashlib
import io
import json
import math
import multiprocessing
import os
import queue
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import casadi as ca
import numpy as np
from tqdm import tqdm

from dynamics import Conventions, Model, ModelSpec, Morphology

from ocp.parallel.workers import default_workers, exit_with_parent, single_threaded_blas_env
from ocp.simulate.shooting import ShootingOptions, SimulationResult, Simulator, check_params

KEY_COLUMNS = ("k_r", "k_d", "k_s", "C_in")
"""The parameter tuple keying a row, in CSV order."""
RESULT_COLUMNS = ("L", "PL", "stroke_amp_deg", "rotation_amp_deg", "deviation_min_deg", "deviation_max_deg")
COLUMNS = KEY_COLUMNS + RESULT_COLUMNS + ("region", "status")
"""Columns of ``sweep.csv``."""
SCHEMES = ("rk4", "cvodes", "idas")
COMPILE = ("auto", "always", "never")
REGIONS = (1, 2, 3, 4)


# --------------------------------------------------------------------------- grid

def axis_values(start, stop, step, name: str = "axis") -> tuple[float, ...]:
    """Values ``start, start + step, ..., <= stop`` (stop included when on the grid).

    Values are ``start + i * step`` rounded to 12 significant digits, so a grid given as
    ``2 20 2`` is exactly ``2.0, 4.0, ..., 20.0`` and keys rows reproducibly.

    Raises ValueError (naming ``name``) for a non-positive step, ``stop < start``,
    non-finite numbers or more than 10^7 values.
    """
    try:
        start, stop, step = float(start), float(stop), float(step)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: START STOP STEP must be numbers, got {start!r} {stop!r} {step!r}") from None
    if not all(math.isfinite(v) for v in (start, stop, step)):
        raise ValueError(f"{name}: START STOP STEP must be finite, got {start} {stop} {step}")
    if step <= 0:
        raise ValueError(f"{name}: STEP must be > 0, got {step:g}")
    if stop < start:
        raise ValueError(f"{name}: STOP ({stop:g}) must be >= START ({start:g})")
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    if n > 10 ** 7:
        raise ValueError(f"{name}: {n} values is too many (at most 10^7); use a larger STEP")
    return tuple(float(f"{start + i * step:.12g}") for i in range(n))


@dataclass(frozen=True)
class SweepGrid:
    """A full-factorial grid of the four coefficients.

    Attributes
    ----------
    k_r, k_d, k_s, C_in : tuple of float
        Values of each coefficient [-]; a single value fixes it.
    """

    k_r: tuple
    k_d: tuple
    k_s: tuple = (33.92,)
    C_in: tuple = (21.0,)

    def __post_init__(self):
        for name in KEY_COLUMNS:
            vals = tuple(float(v) for v in np.atleast_1d(getattr(self, name)))
            if not vals:
                raise ValueError(f"SweepGrid.{name} needs at least one value")
            for v in vals:
                if not math.isfinite(v) or v < 0:
                    raise ValueError(f"SweepGrid.{name} values must be finite and >= 0, got {v!r}")
            object.__setattr__(self, name, vals)

    @classmethod
    def paper(cls) -> "SweepGrid":
        """Section III: k_r = 2..20 step 2, k_d = 30..2010 step 20, k_s = 33.92, C_in = 21."""
        return cls(axis_values(2, 20, 2, "k_r"), axis_values(30, 2010, 20, "k_d"))

    @property
    def shape(self) -> tuple[int, int, int, int]:
        return tuple(len(getattr(self, n)) for n in KEY_COLUMNS)

    def __len__(self) -> int:
        return int(np.prod(self.shape))

    def cases(self) -> list[tuple[float, float, float, float]]:
        """Every case as a key ``(k_r, k_d, k_s, C_in)``, k_r slowest... C_in fastest."""
        return [(a, b, c, d) for a in self.k_r for b in self.k_d for c in self.k_s for d in self.C_in]


# ----------------------------------------------------------------------- simulators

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
        integrator = "idas" if o.scheme == "idas" else "cvodes"
        super().__init__(model, replace(o.shooting, integrator=integrator))

    def _build_integrator(self) -> ca.Function:
        o = self.sweep_options
        if o.scheme == "rk4":
            function, self.compiled = _rk4_transient(self.model, o)
            return function
        if o.scheme == "cvodes":
            return super()._build_integrator(linear_multistep_method=o.linear_multistep_method,
                                             nonlinear_solver_iteration=o.nonlinear_solver_iteration)
        return super()._build_integrator()

    def run_case(self, key: Sequence[float]) -> dict:
        """One CSV row (dict over :data:`COLUMNS`, region blank) of the case ``key``.

        Never raises for a failing case: an exception becomes the row's status.
        """
        k_r, k_d, k_s, C_in = (float(v) for v in key)
        try:
            res = self.run(k_s, k_r, k_d, C_in)
        except Exception as err:  # a case must not stop the sweep; its row says why
            msg = str(err).strip().splitlines()
            return failed_row(key, f"failed: {type(err).__name__}: {msg[-1] if msg else ''}")
        return result_row(key, res)


def result_row(key: Sequence[float], res: SimulationResult) -> dict:
    """CSV row of a simulated case; numbers are NaN unless the result succeeded."""
    row = dict(zip(KEY_COLUMNS, (float(v) for v in key)))
    ok = res.success
    vals = (res.L, res.PL, math.degrees(res.stroke_amp), math.degrees(res.rotation_amp),
            math.degrees(res.deviation_min), math.degrees(res.deviation_max))
    row.update({c: (float(v) if ok else math.nan) for c, v in zip(RESULT_COLUMNS, vals)})
    row.update(region="", status=res.status)
    return row


def failed_row(key: Sequence[float], status: str) -> dict:
    row = dict(zip(KEY_COLUMNS, (float(v) for v in key)))
    row.update({c: math.nan for c in RESULT_COLUMNS})
    row.update(region="", status=status)
    return row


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


@functools.lru_cache(maxsize=8)
def _worker_simulator(options: SweepOptions, spec: ModelSpec, thread: int) -> SweepSimulator:
    """The simulator of one worker thread and model: built on first use, then reused.

    Cached per thread because a CasADi Function's work memory is not shared safely
    between threads (dask workers may run several threads in one process).
    """
    return SweepSimulator(spec.build(), options)


def run_chunk(options: SweepOptions, keys: Sequence[Sequence[float]],
              spec: ModelSpec | None = None) -> tuple[list[dict], bool]:
    """Rows of ``keys`` by this worker's simulator (what executors ship to workers),
    and whether the simulator runs compiled code.

    The model is ``spec.build()`` (default ``ModelSpec()``: ``Conventions()``, the fruit
    fly): a model travels as its spec, small, frozen and picklable, and is rebuilt once per
    worker.
    """
    spec = spec if spec is not None else ModelSpec()
    if not isinstance(spec, ModelSpec):
        raise TypeError(f"run_chunk: spec must be a dynamics.ModelSpec, got {type(spec).__name__}")
    sim = _worker_simulator(options, spec, threading.get_ident())
    rows = []
    for k in keys:
        rows.append(sim.run_case(k))
        if _ROW_QUEUE is not None:
            # each finished case goes to the parent now, not with its chunk: a kill of the
            # sweep then loses only the cases still running
            _ROW_QUEUE.put(rows[-1])
    return rows, sim.compiled


_ROW_QUEUE = None
"""In a local pool worker: the queue on which :func:`run_chunk` sends each finished row."""


def _pool_worker_init(parent_pid: int, row_queue):
    global _ROW_QUEUE
    exit_with_parent(parent_pid)
    # rows are also returned with their chunk, so an unread row may be lost at exit: never
    # block a worker's exit on the queue
    row_queue.cancel_join_thread()
    _ROW_QUEUE = row_queue


# ---------------------------------------------------------------------- CSV store

def _fmt(v) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return str(v)


def _line(row: dict) -> str:
    """One CSV line of ``row``, newline included.

    Quoted where needed (a failure message may hold commas), and on one line: the store
    reads a file line by line, so a message's own line breaks become spaces.
    """
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(
        [" ".join(_fmt(row[c]).splitlines()) for c in COLUMNS])
    return buf.getvalue()


def model_record(conventions: Conventions | ModelSpec | None = None, morphology: Morphology | None = None) -> dict:
    """The model of ``(conventions, morphology)`` as JSON-ready data (what a sweep records).

    ``ModelSpec(conventions, morphology).to_dict()``: the conventions, the morphology's
    fields that take part in its equality (not its ``source`` text) and the insect's name.
    Defaults: ``Conventions()``, the fruit fly. ``conventions`` may also be a whole
    ``ModelSpec`` (then ``morphology`` must be None).
    """
    if isinstance(conventions, ModelSpec):
        if morphology is not None:
            raise ValueError("model_record: give a ModelSpec, or conventions and morphology, not both")
        return conventions.to_dict()
    return ModelSpec(conventions or Conventions(), morphology or Morphology.fruit_fly()).to_dict()


def same_model(a: dict | None, b: dict | None) -> bool:
    """Whether two :func:`model_record` dicts are one model (their conventions and morphology).

    The ``insect`` label is not compared: records written before it existed have none.
    """
    if not (isinstance(a, dict) and isinstance(b, dict)):
        return False
    return all(a.get(part) == b.get(part) for part in ("conventions", "morphology"))


def model_record_path(path: Path | str) -> Path:
    """Where the model record of the sweep CSV ``path`` is kept: ``<stem>.model.json`` beside it."""
    path = Path(path)
    return path.with_name(path.stem + ".model.json")


def recorded_model(path: Path | str) -> dict | None:
    """The :func:`model_record` stored beside the sweep CSV ``path`` (None: none, or unreadable)."""
    try:
        return json.loads(model_record_path(path).read_text())
    except (OSError, ValueError):
        return None


class SweepStore:
    """``sweep.csv``: rows appended and flushed one by one, keyed by ``(k_r, k_d, k_s, C_in)``.

    Opening an existing file reads its finished rows (so those cases are skipped): an
    incomplete last line left by a killed writer is cut off, and any row that is not a
    finished case (see :func:`complete_row`: too few fields, an empty or unknown status,
    "ok" with non-finite numbers) is dropped from the file, so that its case is computed
    again. A file whose header is not :data:`COLUMNS` is refused.

    Parameters
    ----------
    path : path of the CSV
    model : dict, optional
        :func:`model_record` of the model the rows are computed with. A file without rows
        gets it as ``<stem>.model.json`` beside it; a file with rows is refused unless that
        record is there and equal (rows of another model must not be resumed). Without
        ``model`` (reading or classifying a map) no record is checked or written.
    """

    def __init__(self, path: Path | str, model: dict | None = None):
        self.path = Path(path)
        self.done: dict[tuple, dict] = {}
        self.n_dropped = 0
        if self.path.exists() and self.path.stat().st_size > 0:
            self._load()
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with self.path.open("w", newline="") as fh:
                fh.write(",".join(COLUMNS) + "\n")
        if model is not None:
            self._check_model(model)

    def _check_model(self, model: dict):
        if not self.done:
            model_record_path(self.path).write_text(json.dumps(model, indent=2) + "\n")
            return
        stored = recorded_model(self.path)
        if stored is None:
            raise ValueError(f"{self.path} has rows but no readable record of the model they were computed with "
                             f"({model_record_path(self.path).name}); use another --out folder or remove the file")
        if not same_model(stored, model):
            diff = [f"{part}.{k}: {stored.get(part, {}).get(k)!r} there, {v!r} here"
                    for part in ("conventions", "morphology") for k, v in model[part].items()
                    if stored.get(part, {}).get(k) != v]
            raise ValueError(f"{self.path} was computed with another model ({'; '.join(diff) or 'other fields'}); "
                             "use another --out folder or remove the file")

    def _load(self):
        raw = self.path.read_bytes()
        if not raw.endswith(b"\n"):
            # a writer killed mid-line: keep only whole rows
            raw = raw[:raw.rfind(b"\n") + 1]
            with self.path.open("r+b") as fh:
                fh.truncate(len(raw))
        lines = raw.decode(errors="replace").splitlines()
        if not lines:  # killed while writing the header
            self.path.write_text(",".join(COLUMNS) + "\n")
            return
        header = tuple(lines[0].split(",")) if lines else ()
        if header != COLUMNS:
            raise ValueError(f"{self.path} has columns {','.join(header) or '(none)'}, expected "
                             f"{','.join(COLUMNS)}; use another --out folder or remove the file")
        dropped = 0
        for values in csv.reader(lines[1:]):
            parsed = complete_row(values)
            if parsed is None:
                # a line a kill cut short (it may still end in a newline) or a row that
                # claims success without its numbers: the case is not done, compute it again
                dropped += 1
                continue
            self.done[key_of(parsed)] = parsed
        self.n_dropped = dropped
        if dropped:
            # rewrite without them, so that the recomputed rows are not duplicates of a key
            self._write_all(self.done.values())

    def _write_all(self, rows: Iterable[dict]):
        tmp = self.path.with_name(self.path.name + ".tmp")
        with tmp.open("w", newline="") as fh:
            fh.write(",".join(COLUMNS) + "\n")
            for r in rows:
                fh.write(_line(r))
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, self.path)

    def append(self, row: dict) -> bool:
        """Write one row and flush it to the file; False (nothing written) if its key is stored."""
        key = key_of(row)
        if key in self.done:
            return False
        with self.path.open("a", newline="") as fh:
            # one write of a whole line, flushed at once: a kill loses at most this row
            fh.write(_line(row))
            fh.flush()
        self.done[key] = row
        return True

    def rows(self, keys: Iterable[tuple] | None = None) -> list[dict]:
        """Stored rows (all, or those of ``keys`` that are stored, in that order)."""
        if keys is None:
            return list(self.done.values())
        return [self.done[k] for k in keys if k in self.done]

    def rewrite(self, rows: Iterable[dict]):
        """Replace the file's rows atomically (a kill leaves the old or the new file)."""
        self._write_all(list(rows))
        self.done = {}
        self._load()


def key_of(row: dict) -> tuple:
    return tuple(float(row[c]) for c in KEY_COLUMNS)


def parse_row(row: dict) -> dict:
    out = {c: float(row[c]) for c in KEY_COLUMNS}
    out.update({c: (float(row[c]) if row[c] not in ("", None) else math.nan) for c in RESULT_COLUMNS})
    out["region"] = int(row["region"]) if row.get("region") not in ("", None) else ""
    out["status"] = row["status"]
    return out


def complete_row(values: Sequence[str]) -> dict | None:
    """The parsed row of one CSV line's ``values`` if it is a finished case, else None.

    Finished: every column of :data:`COLUMNS` present, finite keys, a region that is blank
    or 1-4, and a status that is either "ok" with finite numbers in every result column,
    or "failed: ..." (its numbers blank or numbers). Anything else (a line cut short, an
    empty or unknown status, "ok" with a NaN or a blank) is a case still to compute.
    """
    if len(values) != len(COLUMNS):
        return None
    row = dict(zip(COLUMNS, values))
    status = row["status"]
    ok = status == "ok"
    if not (ok or status.startswith("failed")):
        return None
    if row["region"] not in ("", *(str(r) for r in REGIONS)):
        return None
    try:
        parsed = parse_row(row)
    except ValueError:
        return None
    if not all(math.isfinite(parsed[c]) for c in KEY_COLUMNS):
        return None
    if ok and not all(math.isfinite(parsed[c]) for c in RESULT_COLUMNS):
        return None
    return parsed


# ----------------------------------------------------------------------- progress

class Progress:
    """The sweep's progress bar: a :class:`tqdm.tqdm` of cases on a stream (default stderr).

    The time left is tqdm's own estimate, an exponential moving average of the rate
    (``smoothing``), so one slow first chunk (workers starting, code compiling) does not
    fix the ETA for the whole run. Cases resumed from the CSV count as done from the
    start but not in the rate.

    Parameters
    ----------
    total : int
        Cases of the grid.
    done : int
        Cases already done (resumed).
    stream : file-like, optional
        Where the bar is drawn (default ``sys.stderr``).
    enabled : bool, optional
        Draw it (default: only when ``stream`` is a terminal, so that logs and pipes get
        no bar redraws).
    smoothing : float
        tqdm's smoothing factor of the rate: 0 averages over the whole run, 1 uses the
        last update only (default 0.3, tqdm's own).
    """

    def __init__(self, total: int, done: int = 0, stream=None, enabled: bool | None = None,
                 smoothing: float = 0.3):
        stream = stream if stream is not None else sys.stderr
        if enabled is None:
            enabled = bool(getattr(stream, "isatty", lambda: False)())
        self.total, self.done = total, done
        self.bar = tqdm(total=total, initial=done, file=stream, disable=not enabled, desc="sweep",
                        unit="case", smoothing=smoothing, mininterval=0.1, dynamic_ncols=True,
                        leave=True)

    def update(self, n: int = 1):
        self.done += n
        self.bar.update(n)

    def close(self):
        self.bar.close()


# ---------------------------------------------------------------------- executors

@dataclass
class SweepReport:
    """What one call of :func:`run_sweep` did.

    Attributes
    ----------
    n_cases : int
        Cases of the grid.
    n_resumed : int
        Cases already in the CSV, not recomputed.
    n_computed : int
        Cases computed by this call.
    n_failed : int
        Failed cases among the grid's rows (any run).
    wall_time : float
        Seconds spent by this call computing [s].
    complete : bool
        Every case of the grid has a row.
    compiled : bool or None
        Whether the RK4 scheme ran compiled (None: not known, e.g. remote workers).
    """

    n_cases: int
    n_resumed: int
    n_computed: int
    n_failed: int
    wall_time: float
    complete: bool
    executor: str
    workers: int
    compiled: bool | None = None

    def as_dict(self) -> dict:
        return asdict(self)


def run_sweep(cases: SweepGrid | Sequence[Sequence[float]], path: Path | str,
              options: SweepOptions | None = None, *, workers: int | None = None,
              executor: str = "local", scheduler=None, max_cases: int | None = None,
              chunk_size: int | None = None, progress: bool | None = None, stream=None,
              model: Model | None = None, spec: ModelSpec | None = None) -> SweepReport:
    """Compute the cases missing from the CSV at ``path`` and append their rows.

    Parameters
    ----------
    cases : SweepGrid or sequence of (k_r, k_d, k_s, C_in)
    path : path of ``sweep.csv`` (created, or resumed when it exists)
    options : SweepOptions
    workers : int, optional
        Local processes (default: the usable cores; 1 runs in this process). Ignored by
        the dask executor, which uses the cluster's workers.
    executor : {"local", "dask"}
    scheduler : str or distributed.Client, optional
        dask only: the scheduler's address (``tcp://host:8786``) or a connected Client.
    max_cases : int, optional
        Stop after computing this many cases (the rest stays missing, for a later call).
    chunk_size : int, optional
        Cases per task (default: enough tasks to balance the workers, at most 50 a task;
        on dask, 1 a task for the error-controlled schemes, whose cases are slow). Local
        workers send each finished row at once, whatever the chunk, and every row is
        written and flushed as it arrives.
    progress : bool, optional
        Draw a progress bar (:class:`Progress`, tqdm) on ``stream`` (default stderr).
        Default: only when that stream is a terminal.
    model : dynamics.Model, optional
        The model of every case (default ``build_model()``), or give
    spec : dynamics.ModelSpec, optional
        the model as its spec (not both). Workers, and this process, rebuild it from its
        spec (see :func:`run_chunk`). A CSV computed with another model is refused
        (ValueError; see :class:`SweepStore`).

    Returns
    -------
    SweepReport
        A failed case is a row with its status, never an exception; the region column is
        left blank (see :func:`classify_regions`).
    """
    options = options or SweepOptions()
    keys = cases.cases() if isinstance(cases, SweepGrid) else [tuple(float(v) for v in k) for k in cases]
    for k in keys:
        if len(k) != 4:
            raise ValueError(f"a case is (k_r, k_d, k_s, C_in), got {k!r}")
        check_params(k[2], k[0], k[1], k[3])
    if executor not in ("local", "dask"):
        raise ValueError(f"executor must be 'local' or 'dask', got {executor!r}")
    if executor == "dask" and scheduler is None:
        raise ValueError("the dask executor needs a scheduler address (--scheduler tcp://HOST:PORT)")
    if max_cases is not None and max_cases < 0:
        raise ValueError(f"max_cases must be >= 0, got {max_cases}")
    keys = list(dict.fromkeys(keys))  # a grid given twice is one case
    if model is not None and spec is not None and ModelSpec.of(model) != spec:
        raise ValueError("run_sweep: give the model or its spec, not two different models")
    spec = spec if spec is not None else (ModelSpec.of(model) if model is not None else ModelSpec())
    if not isinstance(spec, ModelSpec):
        raise TypeError(f"run_sweep: spec must be a dynamics.ModelSpec, got {type(spec).__name__}")
    store = SweepStore(path, model=model_record(spec))
    todo = [k for k in keys if k not in store.done]
    n_resumed = len(keys) - len(todo)
    if max_cases is not None:
        todo = todo[:max_cases]
    workers = default_workers() if workers is None else int(workers)
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    bar = Progress(len(keys), n_resumed, stream=stream, enabled=progress)
    tic = time.perf_counter()
    compiled = None
    if todo:
        if executor == "dask":
            workers, compiled = _dask_run(todo, options, spec, scheduler, store, bar, chunk_size)
        elif workers == 1:
            # the workers' simulator, so that a run does not depend on the number of workers
            sim = _worker_simulator(options, spec, threading.get_ident())
            compiled = sim.compiled
            for k in todo:
                if store.append(sim.run_case(k)):
                    bar.update()
        else:
            compiled = _pool_run(todo, options, spec, workers, store, bar, chunk_size)
    bar.close()
    wall = time.perf_counter() - tic
    rows = store.rows(keys)
    n_failed = sum(1 for r in rows if r["status"] != "ok")
    return SweepReport(len(keys), n_resumed, len(todo), n_failed, wall, len(rows) == len(keys),
                       executor, workers, compiled)


def _chunks(todo: list, slots: int, chunk_size: int | None, cap: int = 50) -> list[list]:
    size = chunk_size or max(1, min(cap, len(todo) // (8 * slots)))
    return [todo[i:i + size] for i in range(0, len(todo), size)]


def _pool_run(todo, options, spec, workers, store, bar, chunk_size):
    """Local processes, one simulator each; a bounded number of chunks in flight.

    Workers are spawned, not forked, so that they import numpy with a single-threaded
    BLAS (see :func:`single_threaded_blas_env`) whatever the parent imported.
    """
    chunks = _chunks(todo, workers, chunk_size)
    ctx = multiprocessing.get_context("spawn")
    row_queue = ctx.Queue()

    def arrived():
        # every row a worker has sent so far (rows of a chunk in flight included)
        out = []
        while True:
            try:
                out.append(row_queue.get_nowait())
            except queue.Empty:
                return out

    def first_done(fs):
        # wake up often: rows arrive one by one, before their chunk completes
        return wait(fs, timeout=0.2, return_when=FIRST_COMPLETED)[0]

    try:
        with single_threaded_blas_env(), \
                ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_pool_worker_init,
                                    initargs=(os.getpid(), row_queue)) as pool:
            return _drain(chunks, lambda c: pool.submit(run_chunk, options, c, spec),
                          4 * workers, store, bar, first_done, arrived)
    finally:
        row_queue.close()
        row_queue.cancel_join_thread()


def _dask_run(todo, options, spec, scheduler, store, bar, chunk_size) -> tuple[int, bool]:
    try:
        import distributed
    except ImportError:
        raise ValueError("the dask executor needs dask.distributed: pip install 'wingbeat[dask]'") from None
    client = scheduler if isinstance(scheduler, distributed.Client) else distributed.Client(scheduler)
    try:
        slots = max(1, sum(client.nthreads().values()))
        # a dask task returns its rows only when done: one slow (error-controlled) case a task,
        # so that a killed sweep loses only the cases running
        chunks = _chunks(todo, slots, chunk_size, cap=50 if options.scheme == "rk4" else 1)
        seq = distributed.as_completed()

        def submit(c):
            fut = client.submit(run_chunk, options, c, spec, pure=False)
            seq.add(fut)
            return fut

        def first_done(fs):
            return {next(seq)}

        compiled = _drain(chunks, submit, 4 * slots, store, bar, first_done)
    finally:
        if client is not scheduler:
            client.close()
    return slots, compiled


def _drain(chunks, submit, in_flight, store, bar, first_done, arrived=None):
    """Keep ``in_flight`` chunks submitted; write each row as it arrives.

    ``first_done(running)`` waits for (some of) the running futures and returns those done
    (possibly none, if it has a timeout); ``arrived()``, if given, returns the rows the
    workers have sent since the last call, ahead of their chunks. A chunk's result
    holds all its rows again, so that none is lost if the queue drops one; a row already
    stored is not written twice. Returns whether every worker ran compiled code.
    """
    pending = iter(chunks)
    running = set()
    compiled = True

    def store_rows(rows):
        for row in rows:
            if store.append(row):
                bar.update()

    for c in pending:
        running.add(submit(c))
        if len(running) >= in_flight:
            break
    while running:
        done = first_done(running)
        if arrived is not None:
            store_rows(arrived())
        for fut in done:
            running.discard(fut)
            rows, chunk_compiled = fut.result()
            compiled = compiled and chunk_compiled
            store_rows(rows)
            nxt = next(pending, None)
            if nxt is not None:
                running.add(submit(nxt))
    return compiled


# ------------------------------------------------------------------------ regions

REGION_RULE = (
    "scores s_X = (X - min X) / (max X - min X) over the ok cases of the map, for X = L, PL and "
    "the deviation extent D = deviation_max - deviation_min; "
    "region 2 (almost no lift): s_L < 1/3; "
    "region 1 (lift with a large, non-planar deviation): s_L >= 1/3 and s_D >= 1/3; "
    "region 3 (best lift and power loading, near-planar: insect-like): s_L >= 1/2, s_PL >= 1/2, s_D < 1/3; "
    "region 4 (some lift, but low lift or power loading): every other ok case; "
    "a quantity constant over the map scores 1 (L, PL) or 0 (D); failed cases: no region")
"""The region rule of :func:`classify_regions`, as stored with the results."""


def classify_regions(rows: Sequence[dict]) -> list:
    """Region (1-4, or "" for a failed case) of each row of a map, by :data:`REGION_RULE`.

    The paper reads four regions off Figure 4 by eye (Section III): 1, small k_r and k_d,
    enough lift, erratic large deviation (R1); 2, almost no lift (R2); 3, the largest,
    best lift and power loading, insect-like (R3); 4, high k_d and low k_r, low lift and
    power loading (R4). This rule puts those words on measured quantities only (never
    on the stiffnesses, nor on the paper's absolute L = 1), each scored against the
    map's own range so that it holds whatever the model's overall lift level:

    ========  =================================================================
    region    rule (s_X = (X - min X) / (max X - min X) over the map's ok cases)
    ========  =================================================================
    2         s_L < 1/3                                   almost no lift
    1         s_L >= 1/3 and s_D >= 1/3                   lift, large deviation
    3         s_L >= 1/2 and s_PL >= 1/2 and s_D < 1/3    best L and PL, planar
    4         any other ok case                           low lift or PL
    ========  =================================================================

    with D = deviation_max_deg - deviation_min_deg the deviation extent. A quantity
    constant over the map marks no case as bad: L and PL score 1, D scores 0.

    Parameters
    ----------
    rows : sequence of dict
        Rows with L, PL, deviation_min_deg, deviation_max_deg and status.

    Returns
    -------
    list of int or ""
    """
    ok = [r["status"] == "ok" and all(math.isfinite(r[c]) for c in RESULT_COLUMNS) for r in rows]
    L = np.array([r["L"] for r in rows], dtype=float)
    PL = np.array([r["PL"] for r in rows], dtype=float)
    D = np.array([r["deviation_max_deg"] - r["deviation_min_deg"] for r in rows], dtype=float)
    mask = np.array(ok, dtype=bool)

    def score(v, if_constant):
        if not mask.any():
            return np.full_like(v, np.nan)
        lo, hi = v[mask].min(), v[mask].max()
        return np.full_like(v, if_constant) if hi == lo else (v - lo) / (hi - lo)

    # a quantity that does not vary over the map marks no case as bad (low L or PL, large D)
    sL, sPL, sD = score(L, 1.0), score(PL, 1.0), score(D, 0.0)
    out = []
    for i, good in enumerate(ok):
        if not good:
            out.append("")
        elif sL[i] < 1 / 3:
            out.append(2)
        elif sD[i] >= 1 / 3:
            out.append(1)
        elif sL[i] >= 1 / 2 and sPL[i] >= 1 / 2:
            out.append(3)
        else:
            out.append(4)
    return out


def region_shares(regions: Sequence) -> list[dict]:
    """Cases and share of the map of each region (failed cases as region "none").

    Returns rows ``{"region", "n_cases", "share"}``, shares summing to 1.
    """
    n = len(regions)
    labels = list(REGIONS) + ["none"]
    counts = {lab: 0 for lab in labels}
    for r in regions:
        counts[r if r in REGIONS else "none"] += 1
    return [{"region": lab, "n_cases": counts[lab], "share": counts[lab] / n if n else math.nan}
            for lab in labels]


def finish_regions(path: Path | str, keys: Sequence[tuple]) -> list[dict]:
    """Classify the map of ``keys`` stored at ``path`` and write the region column.

    Rows of other keys in the file keep theirs. The file is replaced atomically.
    Returns the map's rows (in ``keys`` order) with their regions.
    """
    store = SweepStore(path)
    rows = [dict(r) for r in store.rows(keys)]
    for r, reg in zip(rows, classify_regions(rows)):
        r["region"] = reg
    updated = {key_of(r): r for r in rows}
    store.rewrite([updated.get(k, r) for k, r in store.done.items()])
    return rows
