"""Section IV: the stiffness-optimization problem (:mod:`.problem`), the collocation optimizer
(:mod:`.stiffness`), the paper's GA + Nelder-Mead baseline (:mod:`.baseline`) and their
head-to-head comparison (:mod:`.compare`)."""
