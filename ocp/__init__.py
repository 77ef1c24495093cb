"""wingbeat.ocp: what solves the model.

Subpackages by concept: :mod:`ocp.simulate` (transients from rest), :mod:`ocp.periodic` (periodic
wingbeats as NLPs, their transcriptions, Floquet stability), :mod:`ocp.optimize` (Section IV's
stiffness optimization, the GA + Nelder-Mead baseline), :mod:`ocp.parallel` (workers and
resumable sweeps); :mod:`ocp.analysis` says how a wingbeat's numbers are measured and
:mod:`ocp.identify` fits the model to observed wingbeats.
"""
from ocp.fourier import FourierSeries, fit_fourier
from ocp.simulate.shooting import ShootingOptions, SimulationResult, Simulator, check_params, simulate

__all__ = ["FourierSeries", "fit_fourier", "ShootingOptions", "SimulationResult", "Simulator",
           "check_params", "simulate"]
