"""The studies' figures, one module per study (``studies.plots.category`` for ``studies.category``).

A figure function takes results already computed, writes one PNG through
``studies.atomic.save_figure`` and returns the ``matplotlib.figure.Figure``. Figures are made
with matplotlib's object API (``Figure()``, no global figure manager), which needs no backend:
importing a study never switches matplotlib's, and no figure is left open. What figures of
several studies share is here: the chord snapshots' spacing, the half-strokes' colours and
which half a sample is in (:func:`downstroke`).
"""
from __future__ import annotations

import numpy as np

SNAPSHOT_STEP = 0.025
"""Spacing of the chord snapshots of Figures 6 and 9 [wingbeats] (the paper's 0.025/1)."""
DOWN, UP = "tab:blue", "tab:red"
"""Downstroke and upstroke colours of Figures 6 and 9 and the tip paths."""
LOG_RATIO = 10.0
"""A stiffness axis (Figure 8's panels, the k_d panel of the branches' figure) is logarithmic only
when its values span more than this factor."""


def downstroke(phase) -> np.ndarray:
    """True in the downstroke, the first half of the wingbeat: ``phase < 0.5``.

    ``phase`` [wingbeats] is the time since the wingbeat began, in [0, 1] (a closing sample at 1
    ends the upstroke); a time of any wingbeat is taken modulo 1 first (``np.mod(t_hat, 1)``).
    """
    return np.asarray(phase, float) < 0.5
