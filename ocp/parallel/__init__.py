"""Work side by side and over many cases.

- :mod:`.workers`: spawned worker processes that hold built solvers (``SideBySide``).
- :mod:`.grid`: the cases of a sweep and the row each makes.
- :mod:`.store`: the resumable ``sweep.csv`` and its model record.
- :mod:`.progress`: the tqdm progress bar of a long run.
- :mod:`.sweep`: ``run_sweep``, in this process, a local pool or on dask.
"""
