"""Every figure: simulated trajectories, optimal solutions, sweeps and the thesis' Chapter VII figures.

Figures are matplotlib ``Figure`` objects (no pyplot state, no GUI backend) in the style of :mod:`.style`, saved by
:func:`.save.save_figure`.
"""
