"""Section IV: the stiffness-optimization problem (:mod:`.problem`), the collocation optimizer
(:mod:`.stiffness`), the paper's GA + Nelder-Mead baseline (:mod:`.baseline`), CMA-ES on the
compiled RK4 transient (:mod:`.cmaes`) and their head-to-head comparison (:mod:`.compare`).

``optimize_cmaes`` and ``CMAESOptions`` are importable from here; they load on first use, so
``import ocp.optimize`` stays light (and needs neither cma nor pymoo)."""

_LAZY = {"optimize_cmaes": "ocp.optimize.cmaes", "CMAESOptions": "ocp.optimize.cmaes"}


def __getattr__(name):
    if name in _LAZY:
        import importlib
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'ocp.optimize' has no attribute {name!r}")
