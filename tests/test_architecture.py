"""The layers depend one way (docs/architecture.md), and the validated model cannot be changed.

Dependencies: cli -> report -> verify -> (export, render, imports, view, loads, reach) ->
mechanism ->
(validation, codegen) -> (io, kinematics) -> model, over the shared modules (errors, units,
transforms, ...).  Two checks: every import statement in the source, function-level and
type-checking ones included, read statically (no circle between modules, no arrow to a layer
above or beside); and each layer imported whole in a fresh interpreter.
"""

from __future__ import annotations

import ast
import dataclasses
import json
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pytest

import cad2sim
from conftest import EXAMPLE_NAMES, EXAMPLES

# bottom to top; a layer uses only layers below it, never a sibling
LAYERS = [
    {"ground"},  # errors, units, transforms, text, files, staging, user_cache: they import no layer
    {"model"},
    {"io", "kinematics"},
    {"validation", "codegen"},
    {"mechanism"},
    {"export", "render", "imports", "view", "loads", "reach"},
    {"verify"},
    {"report"},
    {"cli"},
]
LEVEL = {layer: level for level, group in enumerate(LAYERS) for layer in group}
ABOVE = {
    layer: set().union(*LAYERS[level:]) - {layer}
    for level, group in enumerate(LAYERS)
    for layer in group
}
PACKAGE = Path(cad2sim.__file__).parent


def module_imports() -> dict[str, set[str]]:
    """Module -> the cad2sim modules it imports anywhere in its source (``cad2sim.a.b``)."""
    modules = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path

    def known(name: str) -> str:
        while name not in modules:
            name = name.rpartition(".")[0]
        return name

    graph = {}
    for module, path in modules.items():
        package = module if path.name == "__init__.py" else module.rpartition(".")[0]
        found = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                found |= {known(a.name) for a in node.names if a.name.startswith("cad2sim")}
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join([*anchor, *([base] if base else [])])
                if base.split(".")[0] == "cad2sim":
                    for alias in node.names:
                        full = f"{base}.{alias.name}"
                        found.add(full if full in modules else known(base))
        graph[module] = found - {module}
    return graph


def layer_of(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in LEVEL else None


def test_no_module_imports_a_layer_above_or_beside_it():
    wrong = [
        f"{module} imports {target}"
        for module, targets in module_imports().items()
        for target in targets
        if layer_of(module) and layer_of(target) in ABOVE[layer_of(module)]
    ]
    assert not wrong, "\n".join(sorted(wrong))


def test_the_shared_modules_import_no_layer_above_the_readers():
    """display, catalog, version (beside the layers at the package root): usable by every layer
    above the readers."""
    wrong = [
        f"{module} imports {target}"
        for module, targets in module_imports().items()
        for target in targets
        if module.count(".") == 1
        and layer_of(module) is None
        and module not in ("cad2sim", "cad2sim.__main__", "cad2sim.serving")
        and (LEVEL.get(layer_of(target) or "", 0) > LEVEL["io"])
    ]
    assert not wrong, "\n".join(sorted(wrong))


def test_the_import_graph_has_no_circle():
    graph = module_imports()
    graph.pop("cad2sim")  # the package's front door names everything, on first use
    state: dict[str, int] = {}  # 1 on the path being walked, 2 done

    def visit(module: str, path: list[str]) -> None:
        state[module] = 1
        for target in sorted(graph.get(module, ())):
            if state.get(target) == 1:
                circle = path[path.index(target) :] + [target]
                pytest.fail("import circle: " + " -> ".join(circle))
            if target not in state:
                visit(target, [*path, target])
        state[module] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module, [module])


PROBE = """
import importlib, json, pkgutil, sys
layer = importlib.import_module("cad2sim." + sys.argv[1])
if hasattr(layer, "__path__"):
    for info in pkgutil.walk_packages(layer.__path__, layer.__name__ + "."):
        importlib.import_module(info.name)
print(json.dumps(sorted({m.split(".")[1] for m in sys.modules if m.startswith("cad2sim.")})))
"""


@pytest.mark.parametrize("layer", sorted(ABOVE))
def test_a_layer_does_not_load_the_layers_above_it(layer):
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


def _raised(obj: object) -> set[str]:
    """The errors a docstring's ``Raises:`` section names."""
    import inspect
    import re

    doc = inspect.getdoc(obj) or ""
    section = doc.partition("Raises:")[2]
    return set(re.findall(r"^\s{2,}(\w+Error):", section, re.M))


def test_every_error_a_public_function_raises_is_exported():
    import inspect

    import cad2sim.codegen
    import cad2sim.export
    import cad2sim.loads
    import cad2sim.verify

    public = [getattr(cad2sim, name) for name in cad2sim.__all__]
    # the writers the API page documents beside the front door
    public += [
        cad2sim.export.export,
        cad2sim.codegen.write_c,
        cad2sim.verify.verify,
        cad2sim.loads.actuator_loads,
    ]
    members = [
        member
        for owner in public
        if inspect.isclass(owner)
        for _, member in inspect.getmembers(owner)
        if inspect.isfunction(member) or isinstance(member, property)
    ]
    named = set().union(*(_raised(f) for f in [*public, *members]))
    assert named, "the docstrings name the errors they raise"
    missing = sorted(n for n in named if n not in cad2sim.__all__)
    assert not missing, f"raised by public functions, not exported from cad2sim: {missing}"


def test_the_robot_readers_share_one_planner():
    """URDF, MJCF and SDFormat are read into one record and planned by one planner: no reader
    builds a draft, no planner reads a file."""
    graph = module_imports()
    readers = [m for m in graph if m.startswith("cad2sim.io.robots.")]
    assert {"cad2sim.io.robots.urdf", "cad2sim.io.robots.mjcf", "cad2sim.io.robots.sdf"} <= set(
        readers
    )
    for reader in readers:
        assert not any(t.startswith("cad2sim.imports") for t in graph[reader]), reader
    assert "cad2sim.io.robots.record" in graph["cad2sim.imports.robot"]
    assert not {t for t in graph["cad2sim.imports.robot"] if t.startswith("cad2sim.io.robots.")} - {
        "cad2sim.io.robots.record"
    }
