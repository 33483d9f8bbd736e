"""The application layer: the problems (their factories at the top) and the rooms that use them.

``min_time`` and ``max_force`` build the optimal control problems, :mod:`.registry` lists them with how each is
solved, :mod:`.summary` is the one summary of a solution and :mod:`.files` the one writer of tables and JSON.
Subpackages: :mod:`.cli` (the ``kneeocp`` command line), :mod:`.studies` (compare, convergence, sweep),
:mod:`.thesis` (the thesis' Chapter VII runs and their reproduction) and :mod:`.plots` (every figure).
"""
