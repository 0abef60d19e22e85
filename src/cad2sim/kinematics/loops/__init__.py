"""Parallel substructures (closed loops): closure equations, the numeric solver, closed forms,
and the registry through which plugins are found."""
