"""The studies' figures, one module per study (``studies.plots.category`` for ``studies.category``).

A figure function takes results already computed, writes one PNG through
``studies.atomic.save_figure`` and returns the ``matplotlib.figure.Figure``. Figures are made
with matplotlib's object API (``Figure()``, no global figure manager), which needs no backend:
importing a study never switches matplotlib's, and no figure is left open.
"""
