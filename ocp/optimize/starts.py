"""Where the stiffness optimizer's Ipopt runs start (the start strategies).

A start is a :class:`Start` record (objective, params, guess, name): the NLP it runs, the
coefficients it starts from, the wingbeat that guesses the orbit (a ``(t, x)`` pair, a previous
``PeriodicResult`` or ``"shooting"``), and its name in the optimizer's records. :class:`Starts`
makes them:

- the first start (``StiffnessOptions.first_start``, named ``first_start_name``; default the
  geometric middle of the bounds, the studies give Table II's R3), guessed by a transient;
- ``scan``: the best point of a coarse shooting scan over the free stiffnesses
  (``StiffnessOptions.scan``; by L for ``max_L``, by PL among the points with L >= min_lift for
  ``max_PL``, among the points within the amplitude bound where there are any). By default the
  scan runs the compiled fixed-step RK4 of :mod:`ocp.simulate.rk4`: it only ranks starts, and
  every candidate is verified later;
- ``continuation(C)``: an optimum of the same optimizer at another C_in;
- ``max-L point``: phase 1's best orbit, as a start of phase 2;
- when no candidate passed the checks, recovery starts: ``stable-branch(...)``, the stable
  orbits the check transients reached at the rejected candidates' stiffnesses, and (k_d free)
  ``stiff-deviation``, the first start with k_d at its upper bound.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from dynamics import Model
from ocp.optimize.options import SCAN_SAMPLES_PER_WINGBEAT, StiffnessOptions, check_first_start
from ocp.optimize.problem import StiffnessProblem
from ocp.optimize.solvers import OBJECTIVES
from ocp.periodic.problem import PeriodicResult
from ocp.simulate.rk4 import SweepOptions, SweepSimulator
from ocp.simulate.shooting import ShootingOptions, SimulationResult, Simulator

FINER_RK4 = 4
"""Step refinement of a scan transient that fixed-step RK4 lost (the scan's step is beyond the
scheme's stability limit at category A's k_d = 5e4; 4x the steps are within it there and land on
CVODES's cycle means, tests/ocp/optimize/test_starts.py; figures in docs/performance.md)."""


# eq=False: params and guess hold dicts and arrays, which have no truthful value equality (a
# Start equals only itself, and hashes by identity)
@dataclass(frozen=True, eq=False)
class Start:
    """One Ipopt start of the stiffness optimizer (:meth:`ocp.optimize.solvers.StartSolvers.attempt`).

    Picklable: it travels to the optimizer's spawned workers.

    Attributes
    ----------
    objective : {"max_L", "max_PL"}
        The NLP it runs (phase 1 or phase 2); anything else raises ValueError.
    params : dict
        The coefficients it starts from: k_s, k_r, k_d [-] and C_in [-] (C_in is the problem's,
        the stiffnesses the start's; fixed ones filled, :meth:`Starts.params`). A copy of the
        mapping given.
    guess : (t, x) pair, PeriodicResult or "shooting"
        The wingbeat that guesses the orbit: times t [wingbeats], shape (n,), and states x
        (angles [rad], rates [rad per wingbeat]), shape (6, n), over one wingbeat (a transient's
        last); a previous periodic orbit; or "shooting" (the NLP runs its own transient from rest).
    name : str
        What the optimizer's records call it (``Attempt.start``; ``starts``, ``rejected``).
    """

    objective: str
    params: dict
    guess: tuple[np.ndarray, np.ndarray] | PeriodicResult | str
    name: str

    def __post_init__(self):
        if self.objective not in OBJECTIVES:
            raise ValueError(f"Start.objective must be one of {OBJECTIVES}, got {self.objective!r}")
        # the producers share coefficient dicts between the starts of both phases
        object.__setattr__(self, "params", dict(self.params))


@dataclass
class FreshStarts:
    """The starts of one C_in that need no earlier result: the first start and the scan's best points.

    Attributes
    ----------
    first : dict
        The first start's coefficients at this C_in (:meth:`Starts.first_params`).
    first_run : SimulationResult
        Its scan transient (the guess).
    best_L, best_PL : dict
        The scan points (:meth:`Starts.scan` rows) of the largest L, and of the largest PL
        among those with L >= min_lift (``best_L`` when there is none); amplitudes within bound.
        Where no scan point is within the bound, ``best_L`` is the largest L among those whose
        transient succeeded (a start beyond the bound, which the NLP then enforces).
    """

    first: dict
    first_run: SimulationResult
    best_L: dict
    best_PL: dict


class Starts:
    """The start strategies of one optimizer (its model, options and problem template).

    Parameters
    ----------
    model : dynamics.Model
    options : StiffnessOptions
    template : StiffnessProblem
        Category, free stiffnesses, bounds and min_lift.

    Attributes
    ----------
    scanner : Simulator
        The scan's simulator.
    scheme : str
        What it runs: "rk4", "rk4 (CasADi VM)" or "cvodes".
    """

    def __init__(self, model: Model, options: StiffnessOptions, template: StiffnessProblem):
        self.model, self.options, self.template = model, options, template
        first = check_first_start(options.first_start, "StiffnessOptions", template.free)
        self.first = first if first is not None else template.middle()
        self.first_name = options.first_start_name
        self.scanner, self.scheme = self._build_scanner()
        self._fallback = None
        self._finer = None

    def _build_scanner(self):
        """The scan's simulator and the scheme it runs ("rk4", "rk4 (CasADi VM)" or "cvodes")."""
        o = self.options
        sh = self._shooting()
        if o.scan_scheme in ("auto", "rk4"):
            steps = o.scan_rk4_steps_per_wingbeat // SCAN_SAMPLES_PER_WINGBEAT
            try:
                sim = SweepSimulator(self.model, SweepOptions(scheme="rk4", steps_per_sample=steps, shooting=sh,
                                                              compile="always" if o.scan_scheme == "auto" else "auto"))
                return sim, "rk4" if sim.compiled else "rk4 (CasADi VM)"
            except RuntimeError:
                if o.scan_scheme == "rk4":
                    raise
        return Simulator(self.model, sh), "cvodes"

    def _shooting(self) -> ShootingOptions:
        o = self.options
        return ShootingOptions(n_wingbeats=o.scan_wingbeats, n_average=o.scan_average,
                               samples_per_wingbeat=SCAN_SAMPLES_PER_WINGBEAT, analysis=o.analysis)

    def first_params(self, C_in: float, **changes) -> dict:
        """The four coefficients of the first start at ``C_in``, with ``changes`` to its stiffnesses."""
        return self.params({**self.first, **changes}, C_in)

    def params(self, values: dict, C_in: float) -> dict:
        """The four coefficients of a start: the free stiffnesses of ``values``, the fixed ones, C_in."""
        p = self.template.full_params({n: values[n] for n in self.template.free})
        p["C_in"] = float(C_in)
        return p

    def scan(self, C_in: float) -> list[dict]:
        """Coarse shooting scan over the free stiffnesses at ``C_in``: one dict per point
        (params, result, L, PL, amp_ok)."""
        free = self.template.free
        axes = [self.options.scan[n] for n in free]
        rows = []
        for vals in itertools.product(*axes):
            params = self.template.full_params(dict(zip(free, vals)))
            params["C_in"] = float(C_in)
            res = self.run(params)
            rows.append(dict(params=params, result=res, L=res.L if res.success else -math.inf,
                             PL=res.PL if res.success else -math.inf,
                             amp_ok=res.success and max(res.stroke_amp, res.rotation_amp, res.deviation_amp)
                             <= self.options.amplitude_bound))
        return rows

    def run(self, params: dict) -> SimulationResult:
        """One scan transient. Where fixed-step RK4 fails (it blows up on category A's stiff
        k_d = 5e4, beyond its step's stability limit) it is rerun by RK4 at
        :data:`FINER_RK4` times more steps. Where that one blows up too (a state not finite), it
        is rerun by CVODES, whose steps adapt; a finite motion that leaves the model's range at
        the finer step is reported as it is."""
        res = self.scanner.run(**params)
        if res.success or self.scheme == "cvodes":
            return res
        if self._finer is None:
            steps = FINER_RK4 * self.options.scan_rk4_steps_per_wingbeat // SCAN_SAMPLES_PER_WINGBEAT
            self._finer = SweepSimulator(self.model, SweepOptions(scheme="rk4", steps_per_sample=steps,
                                                                  shooting=self._shooting()))
        res = self._finer.run(**params)
        # a finite motion that leaves the model's range at 4x the steps is the motion's, not the
        # step's: CVODES agreed where it was compared (docs/performance.md)
        if res.success or (res.x.size and np.all(np.isfinite(res.x))):
            return res
        if self._fallback is None:
            self._fallback = Simulator(self.model, self._shooting())
        return self._fallback.run(**params)

    def fresh(self, C_in: float) -> FreshStarts:
        """The first start and the scan at ``C_in`` (:class:`FreshStarts`)."""
        first = self.first_params(C_in)
        scan = self.scan(C_in)
        # where every point breaks the bound the largest L still ranks them (not the grid's first
        # point, which a max over no admissible point returned before)
        within = [r for r in scan if r["amp_ok"]] or scan
        best_l = max(within, key=lambda r: r["L"])
        feas = [r for r in scan if r["amp_ok"] and r["L"] >= self.template.min_lift]
        best_pl = max(feas, key=lambda r: r["PL"]) if feas else best_l
        return FreshStarts(first, self.run(first), best_l, best_pl)

    def _fresh(self, objective: str, fresh: FreshStarts | None, best: str) -> list[Start]:
        """The first start and the scan point ``fresh.<best>`` as starts of ``objective`` (those whose
        transient ran)."""
        if fresh is None:
            return []
        row, starts = getattr(fresh, best), []
        if fresh.first_run.success:
            starts.append(Start(objective, fresh.first, fresh.first_run.last_cycles(1), self.first_name))
        if row["result"].success:
            starts.append(Start(objective, row["params"], row["result"].last_cycles(1), "scan"))
        return starts

    def max_L(self, fresh: FreshStarts | None, previous, C_in: float) -> list[Start]:
        """Phase 1's starts: the first start and the scan's best L (``fresh``), then continuation from
        ``previous`` results' max-L orbits."""
        starts = self._fresh("max_L", fresh, "best_L")
        for prev in previous:
            prev_l = prev.extra.get("max_L_result")
            if isinstance(prev_l, PeriodicResult) and prev_l.success:
                starts.append(Start("max_L", {**prev_l.params, "C_in": C_in}, prev_l, f"continuation({prev.C_in:g})"))
        return starts

    def max_PL(self, fresh: FreshStarts | None, max_l_point: PeriodicResult | None, previous,
               C_in: float) -> list[Start]:
        """Phase 2's starts: the first start and the scan's best PL (``fresh``), the max-L point (None: it was
        already tried), then continuation from ``previous`` verified optima."""
        starts = self._fresh("max_PL", fresh, "best_PL")
        if max_l_point is not None:
            lr = max_l_point
            starts.append(Start("max_PL", lr.params, (lr.t[:-1], lr.x[:, :-1]), "max-L point"))
        for prev in previous:
            prev_pl = prev.extra.get("periodic")
            if isinstance(prev_pl, PeriodicResult) and prev_pl.success and prev.status == "ok":
                starts.append(Start("max_PL", {**prev_pl.params, "C_in": C_in}, prev_pl,
                                    f"continuation({prev.C_in:g})"))
        return starts

    def recovery(self, objective: str, rejected: list, C_in: float, same) -> list[Start]:
        """New starts when no candidate passed: the stable orbits the transients reached at the
        rejected candidates' stiffnesses (one per distinct orbit, ``same(a, b, "L")`` deciding,
        at most ``recovery_starts``), and (k_d free) a deviation-suppressed start."""
        starts, seen = [], []
        for a in rejected:
            tr = a.verification.transient if a.verification is not None else None
            if tr is None or not tr.success or any(same(a, b, "L") for b in seen):
                continue
            seen.append(a)
            starts.append(Start(objective, a.result.params, tr.last_cycles(1), f"stable-branch({a.start})"))
            if len(starts) >= self.options.recovery_starts:
                break
        if "k_d" in self.template.free:
            p = self.first_params(C_in, k_d=self.template.bounds["k_d"][1])
            sim = self.run(p)
            if sim.success:
                starts.append(Start(objective, p, sim.last_cycles(1), "stiff-deviation"))
        return starts
