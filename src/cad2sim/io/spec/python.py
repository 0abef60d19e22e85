"""Read ``mechanism.py``: a Python module defining one :class:`MechanismSpec` subclass.

This is the spec format of the original CAD-2-SIM paper.  Loading it **runs the module's code**,
so only load models you trust.
"""

from __future__ import annotations

import importlib.util
import inspect
import sys
import traceback
from pathlib import Path
from typing import Any, ClassVar

from cad2sim.ground import files
from cad2sim.ground.errors import Problem
from cad2sim.ground.text import shown_name
from cad2sim.io.spec.parse import SPEC_FIELDS


class MechanismSpec:
    """Base class of a Python mechanism spec; the class attributes mirror ``mechanism.yaml``.

    Example::

        class Scara(cad2sim.MechanismSpec):
            name = "scara"
            units = {"length": "mm", "angle": "deg"}
            links = {1: "base", 2: "arm"}
            joints = {(1, 2): {"type": "revolute", "limits": (-170, 170)}}
    """

    name: ClassVar[str]
    units: ClassVar[dict[str, str]]
    links: ClassVar[dict[int, str]]
    joints: ClassVar[dict[Any, dict[str, Any]]]
    tree: ClassVar[list[Any]]
    tolerances: ClassVar[dict[str, float]]
    substructures: ClassVar[list[dict[str, Any]]]

    end_effectors: ClassVar[list[str] | dict[str, dict[str, Any]]]

    FIELDS: ClassVar[tuple[str, ...]] = SPEC_FIELDS

    @classmethod
    def to_dict(cls) -> dict[str, Any]:
        """The spec as the same plain mapping ``mechanism.yaml`` gives."""
        return {f: getattr(cls, f) for f in cls.FIELDS if hasattr(cls, f)}


def read_python_spec(path: Path, label: str) -> tuple[dict[str, Any] | None, list[Problem]]:
    """Import ``path`` and return its one MechanismSpec subclass as a mapping."""
    module_name = f"cad2sim_user_spec_{abs(hash(path.resolve()))}"
    refused = files.problem(path, files.TEXT_LIMIT, inside=path.parent)
    if refused is not None:
        return None, [Problem(label, "", refused)]
    try:
        loader_spec = importlib.util.spec_from_file_location(module_name, path)
        if loader_spec is None or loader_spec.loader is None:
            return None, [Problem(label, "", "cannot be imported as a Python module")]
        module = importlib.util.module_from_spec(loader_spec)
        sys.modules[module_name] = module
        try:
            loader_spec.loader.exec_module(module)
        finally:
            sys.modules.pop(module_name, None)
    except KeyboardInterrupt:
        raise
    except BaseException as error:  # sys.exit or the like in the spec: reported, not obeyed
        frames = traceback.extract_tb(error.__traceback__)
        own = [f for f in frames if Path(f.filename).resolve() == path.resolve()]
        where = f"line {own[-1].lineno}" if own else ""  # the user's line, not a library's
        message = f"raised {type(error).__name__}: {shown_name(str(error))}"
        return None, [Problem(label, where, message)]
    classes = [
        obj
        for obj in vars(module).values()
        if inspect.isclass(obj)
        and issubclass(obj, MechanismSpec)
        and obj is not MechanismSpec
        and obj.__module__ == module_name
    ]
    if len(classes) != 1:
        found = ", ".join(c.__name__ for c in classes) or "none"
        return None, [
            Problem(
                label, "", f"expected exactly one subclass of cad2sim.MechanismSpec, found {found}"
            )
        ]
    return classes[0].to_dict(), []
