"""Studies over solves of a registered problem: one problem on every model (:mod:`.compare`), mesh convergence
(:mod:`.convergence`) and parameter sweeps (:mod:`.sweep`), each row a flat view of the solution's summary."""
