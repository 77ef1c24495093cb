"""wingbeat.ocp: what solves the model (shooting; periodic orbits; optimization)."""
from ocp.fourier import FourierSeries, fit_fourier
from ocp.simulate.shooting import ShootingOptions, SimulationResult, Simulator, check_params, simulate

__all__ = ["FourierSeries", "fit_fourier", "ShootingOptions", "SimulationResult", "Simulator",
           "check_params", "simulate"]
