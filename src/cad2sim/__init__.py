"""cad2sim: mechanisms from CAD (two-frame convention) to validated kinematics and simulators.

>>> import cad2sim
>>> mech = cad2sim.load("examples/planar_2r")
>>> mech.coordinates
['q_1_2', 'q_2_3']
"""

from collections.abc import Mapping
from typing import Any

from cad2sim.build import build_model
from cad2sim.errors import (
    AssemblyError,
    Cad2SimError,
    Cad2SimWarning,
    InputError,
    LimitWarning,
    ModelError,
    Problem,
)
from cad2sim.io.spec_python import MechanismSpec
from cad2sim.mechanism import Mechanism, load

__version__ = "0.1.0"


def build(spec: Mapping[str, Any], frames: Mapping[str, Any]) -> Mechanism:
    """A mechanism from memory: a spec mapping (as ``mechanism.yaml``) and frame name -> 4x4 pose
    at the zero configuration in the spec's length unit.  Validated like a model folder."""
    return Mechanism(build_model(spec, frames))


__all__ = [
    "AssemblyError",
    "Cad2SimError",
    "Cad2SimWarning",
    "InputError",
    "LimitWarning",
    "Mechanism",
    "MechanismSpec",
    "ModelError",
    "Problem",
    "__version__",
    "build",
    "load",
]
