"""The layers depend one way (docs/architecture.md), and the validated model cannot be changed.

Dependencies: cli -> report -> verify -> (export, render, drafts) -> mechanism -> validation ->
(io, kinematics) -> model -> (errors, units, transforms).  Each layer is imported whole in a
fresh interpreter and must not have loaded a layer above it or beside it.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from collections.abc import Mapping
from types import MappingProxyType

import numpy as np
import pytest

import cad2sim
from conftest import EXAMPLE_NAMES, EXAMPLES

# bottom to top; a layer loads only layers below it, never a sibling
LAYERS = [
    {"model"},
    {"io", "kinematics"},
    {"validation"},
    {"mechanism"},
    {"export", "render", "drafts", "codegen", "view"},
    {"verify"},
    {"report"},
    {"cli"},
]
ABOVE = {
    layer: set().union(*LAYERS[level:]) - {layer}
    for level, group in enumerate(LAYERS)
    for layer in group
}

PROBE = """
import importlib, json, pkgutil, sys
layer = importlib.import_module("cad2sim." + sys.argv[1])
if hasattr(layer, "__path__"):
    for info in pkgutil.walk_packages(layer.__path__, layer.__name__ + "."):
        importlib.import_module(info.name)
print(json.dumps(sorted({m.split(".")[1] for m in sys.modules if m.startswith("cad2sim.")})))
"""


@pytest.mark.parametrize("layer", sorted(ABOVE))
def test_a_layer_does_not_import_the_layers_above_it(layer):
    run = subprocess.run(
        [sys.executable, "-c", PROBE, layer], capture_output=True, text=True, check=True
    )
    loaded = set(json.loads(run.stdout))
    assert not loaded & ABOVE[layer], f"cad2sim.{layer} loads {sorted(loaded & ABOVE[layer])}"


def mutable_parts(value: object, where: str, seen: set[int]) -> list[str]:
    """Every place reachable from ``value`` that a caller could change."""
    if id(value) in seen or isinstance(value, str | int | float | bool | type(None)):
        return []
    seen.add(id(value))
    found = []
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        if not type(value).__dataclass_params__.frozen:  # type: ignore[attr-defined]
            found.append(f"{where}: {type(value).__name__} is not frozen")
        for f in dataclasses.fields(value):
            found += mutable_parts(getattr(value, f.name), f"{where}.{f.name}", seen)
    elif isinstance(value, np.ndarray):
        if value.flags.writeable:
            found.append(f"{where}: writable array")
    elif isinstance(value, MappingProxyType):
        for key, item in value.items():
            found += mutable_parts(item, f"{where}[{key!r}]", seen)
    elif isinstance(value, Mapping | list | set | dict):
        found.append(f"{where}: mutable {type(value).__name__}")
    elif isinstance(value, tuple | frozenset):
        for n, item in enumerate(value):
            found += mutable_parts(item, f"{where}[{n}]", seen)
    return found


@pytest.mark.parametrize("example", EXAMPLE_NAMES)
def test_nothing_reachable_from_a_loaded_model_can_be_changed(example):
    model = cad2sim.load(EXAMPLES / example).model
    found = mutable_parts(model, "model", set())
    for name in ("link", "joint", "frame", "parent"):  # the derived lookups too
        found += mutable_parts(getattr(model, name), f"model.{name}", set())
    assert not found, "\n".join(found)


def test_a_joint_parameter_cannot_be_changed_behind_the_kinematics():
    model = cad2sim.load(EXAMPLES / "screw_jack").model
    screw = next(j for j in model.joints if j.type == "screw")
    with pytest.raises(TypeError):
        screw.parameters["lead"] = 1.0  # type: ignore[index]
    with pytest.raises(AttributeError):
        model.inertials.clear()  # type: ignore[attr-defined]
    with pytest.raises(TypeError):
        model.inertials[1] = model.inertials[2]  # type: ignore[index]
