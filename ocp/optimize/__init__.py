"""Section IV: the stiffness-optimization problem (:mod:`.problem`), the collocation optimizer
(:mod:`.stiffness`), the paper's GA + Nelder-Mead baseline (:mod:`.baseline`), CMA-ES on the
compiled RK4 transient (:mod:`.cmaes`) and their head-to-head comparison (:mod:`.compare`)."""
