"""Workspace, dexterity and singularity maps of a mechanism (closed loops included), on every
core or on a Dask cluster: :func:`workspace` runs one, :class:`Workspace` holds it."""

from cad2sim.reach.result import Workspace
from cad2sim.reach.run import workspace

__all__ = ["Workspace", "workspace"]
