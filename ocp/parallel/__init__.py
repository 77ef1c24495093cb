"""Work side by side: spawned worker processes that hold built solvers (:mod:`.workers`)."""
