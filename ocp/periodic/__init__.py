"""Periodic wingbeats as an NLP: the problem (:mod:`.problem`) apart from its transcription
(:mod:`.collocation`, :mod:`.multiple_shooting`, both providing :class:`.base.Transcription`), and
the Floquet multipliers of an orbit (:mod:`.floquet`)."""
from ocp.periodic.collocation import Collocation
from ocp.periodic.multiple_shooting import MultipleShooting
from ocp.periodic.problem import PeriodicProblem, PeriodicResult, PeriodicSolver, SolverOptions

__all__ = ["Collocation", "MultipleShooting", "PeriodicProblem", "PeriodicResult", "PeriodicSolver", "SolverOptions"]
