"""Transients from rest: CVODES and IDAS shooting (:mod:`.shooting`), fixed-step RK4 for maps."""
from ocp.simulate.shooting import MOTION_RANGE, ShootingOptions, SimulationResult, Simulator, check_params, simulate

__all__ = ["MOTION_RANGE", "ShootingOptions", "SimulationResult", "Simulator", "check_params", "simulate"]
