"""wingbeat.dynamics: the wing/thorax oscillator as symbolic CasADi expressions."""
from .conventions import Conventions
from .equations import PARAM_NAMES, STATE_NAMES
from .model import Model, build_model
from .morphology import Morphology

__all__ = ["Conventions", "Morphology", "Model", "build_model", "STATE_NAMES", "PARAM_NAMES"]
