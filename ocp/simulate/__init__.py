"""Transients from rest: CVODES and IDAS shooting (:mod:`.shooting`) and, for maps, the fixed-step
RK4 scheme with the same interface (:mod:`.rk4`)."""
from ocp.simulate.shooting import MOTION_RANGE, ShootingOptions, SimulationResult, Simulator, check_params, simulate

__all__ = ["MOTION_RANGE", "ShootingOptions", "SimulationResult", "Simulator", "check_params", "simulate"]
