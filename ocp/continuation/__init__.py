"""Numerical continuation of periodic orbits in one parameter, with bifurcation detection, and of
their bifurcations in two.

- :mod:`ocp.continuation.arclength`: pseudo-arclength predictor-corrector over any residual
  ``F(u, lam) = 0`` with its Jacobians (step control, folds passed).
- :mod:`ocp.continuation.periodic`: the periodic-orbit residual ``x(T) - x0`` of a T-periodic
  forced ODE ``casadi.Function (x, t, p) -> xdot``, by CVODES with the variational equations
  (the monodromy, hence the Floquet multipliers, at every corrector step).
- :mod:`ocp.continuation.bifurcations`: test functions (fold, branch point, period doubling,
  torus) and their zeros located on the branch.
- :mod:`ocp.continuation.confirm`: each change of stability confirmed by CVODES transients
  from the orbits on both sides.
- :mod:`ocp.continuation.follow`: all of it on one branch (:func:`ocp.continuation.follow.follow`).
- :mod:`ocp.continuation.curves`: a located bifurcation followed in a second parameter (fold,
  period doubling, torus; a branch point on the half-period map of a symmetric orbit), its cusps
  and strong resonances located.
- :mod:`ocp.continuation.records`: the frozen records (``BranchPoint``, ``Bifurcation``, ``Branch``;
  ``CurvePoint``, ``CurveSpecial``, ``CurveEnd``, ``Curve``).
- :mod:`ocp.continuation.wing`: the wing model's branches (start from a transient or a
  periodic solve, L and PL of each orbit).

See docs/continuation.md.
"""
