"""The validation layer: from what the readers found to a validated, immutable Model.

``io`` reads files into neutral records and reports what it cannot read; this layer runs every
check of the initial traversal on them — names, frame placement, the tree, the loops (mobility,
zero-pose singularity, solver resolution) — and returns a Model or raises one ModelError listing
every problem.  After it, nothing that builds kinematics on a Model can fail.
"""

from cad2sim.validation.assemble import build_model, load_model

__all__ = ["build_model", "load_model"]
