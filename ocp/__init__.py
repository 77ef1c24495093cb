"""wingbeat.ocp: what solves the model (shooting; periodic orbits; optimization)."""
from .fourier import FourierSeries, fit_fourier
from .shooting import ShootingOptions, SimulationResult, Simulator, check_params, simulate

__all__ = ["FourierSeries", "fit_fourier", "ShootingOptions", "SimulationResult", "Simulator",
           "check_params", "simulate"]
