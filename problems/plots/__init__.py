"""Every figure: simulated trajectories, optimal solutions, sweeps, mesh convergence and the thesis' Chapter VII
figures.

Each figure has a ``..._figure`` function that returns a matplotlib ``Figure`` (no pyplot state, no GUI backend; the
tests inspect it) and a ``plot_...`` function that writes it with :func:`.save.save_figure`. The style, the
titles (problem, model, mesh and result), the units and the ``--degrees`` conversion are in :mod:`.style`.
"""
