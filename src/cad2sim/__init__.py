"""cad2sim: mechanisms from CAD (two-frame convention) to validated kinematics and simulators.

>>> import cad2sim
>>> mech = cad2sim.load("examples/planar_2r")
>>> mech.coordinates
['q_1_2', 'q_2_3']

The names below the errors are imported on first use, so that importing one layer of the
package (``cad2sim.model``, say) does not load the layers above it.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from cad2sim.ground.errors import (
    AssemblyError,
    Cad2SimError,
    Cad2SimWarning,
    ExportError,
    InexpressibleError,
    InputError,
    LimitWarning,
    ModelError,
    Problem,
)
from cad2sim.version import __version__

if TYPE_CHECKING:
    from cad2sim.imports import (
        IMPORTERS,
        Imported,
        import_,
        import_freecad,
        import_mjcf,
        import_sdf,
        import_step,
        import_urdf,
    )
    from cad2sim.io.spec.python import MechanismSpec
    from cad2sim.mechanism import Mechanism, load
    from cad2sim.reach import Workspace, workspace
    from cad2sim.view import Viewer

_LAZY = {
    "Mechanism": "cad2sim.mechanism",
    "load": "cad2sim.mechanism",
    "MechanismSpec": "cad2sim.io.spec.python",
    "Viewer": "cad2sim.view",
    "IMPORTERS": "cad2sim.imports",
    "Imported": "cad2sim.imports",
    "import_": "cad2sim.imports",
    "import_freecad": "cad2sim.imports",
    "import_mjcf": "cad2sim.imports",
    "import_sdf": "cad2sim.imports",
    "import_step": "cad2sim.imports",
    "import_urdf": "cad2sim.imports",
    "workspace": "cad2sim.reach",
    "Workspace": "cad2sim.reach",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'cad2sim' has no attribute {name!r}")


def build(spec: Mapping[str, Any], frames: Mapping[str, Any]) -> Mechanism:
    """A mechanism from memory: a spec mapping (as ``mechanism.yaml``) and frame name -> 4x4 pose
    at the zero configuration in the spec's length unit.  Validated like a model folder.

    Raises:
        ModelError: every problem found in the spec and the frames.
    """
    from cad2sim.mechanism import Mechanism
    from cad2sim.validation import build_model

    return Mechanism(build_model(spec, frames))


__all__ = [
    "IMPORTERS",
    "AssemblyError",
    "Cad2SimError",
    "Cad2SimWarning",
    "ExportError",
    "Imported",
    "InexpressibleError",
    "InputError",
    "LimitWarning",
    "Mechanism",
    "MechanismSpec",
    "ModelError",
    "Problem",
    "Viewer",
    "Workspace",
    "__version__",
    "build",
    "import_",
    "import_freecad",
    "import_mjcf",
    "import_sdf",
    "import_step",
    "import_urdf",
    "load",
    "workspace",
]
