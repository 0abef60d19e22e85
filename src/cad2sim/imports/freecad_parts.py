"""``cad2sim import-freecad`` on a document whose parts no Assembly4 attachment or FreeCAD 1.0
joint ties together (A2plus or Assembly3 parts, Assembly4 variant links, old Assembly4
constraints, plain parts): every part becomes a link fixed at its saved placement, and the draft
says which workbench placed them and what the user must add.  Never an empty draft: a document
with no parts at all is refused with what it holds."""

from __future__ import annotations

from collections import Counter
from functools import partial

from cad2sim.ground.errors import ModelError, Problem
from cad2sim.ground.text import inert
from cad2sim.imports.cad import fixed_draft
from cad2sim.imports.draft import Draft
from cad2sim.io.cad_names import identifier, unique
from cad2sim.io.freecad.document import FcDocument
from cad2sim.io.freecad.links import FcAssembly
from cad2sim.io.freecad.shapes import KINDS, component_mesh

PART_TYPES = ("Part::Feature", "Part::FeaturePython", "PartDesign::Body", "App::Part")


def plan_parts(assembly: FcAssembly) -> Draft:
    """A draft of fixed links, one per top-level part.

    Raises:
        ModelError: the document holds no parts.
    """
    document = assembly.document
    label = assembly.path.name
    parts = [
        o.name
        for o in document.objects.values()
        if o.type in PART_TYPES
        and o.placement is not None
        and not _inside_part(document.container, document.objects, o.name)
    ]
    if not parts:
        kinds = Counter(o.type for o in document.objects.values())
        listed = ", ".join(
            f"{count} {KINDS.get(kind, (kind, kind))[count != 1]}"
            for kind, count in kinds.most_common(6)
        )
        raise ModelError(
            [Problem(label, "", f"holds {listed or 'nothing'} and no parts: nothing to draft")]
        )
    workbench = _workbench(document)
    names = unique(
        [identifier(assembly.path.stem)] + [identifier(document.objects[p].label) for p in parts]
    )
    notes = list(assembly.warnings)
    notes.append(
        f"{label}: its {len(parts)} parts are placed by {workbench}, which cad2sim does not "
        f"read; drafted fixed at their placements: give each moving part its joint"
    )
    comments = [
        f"Draft written by cad2sim import-freecad from {inert(label)}: complete it.",
        f"Its parts are placed by {workbench}, which cad2sim does not read: every part is",
        "a link fixed at its saved placement. Give each moving part its joint: its type",
        "here and its two frames F_i_j_i, F_i_j_j in frames.csv (at the joint's anchor,",
        "z along its axis), or build the assembly with FreeCAD's Assembly workbench",
        "(FreeCAD 1.0), whose joints import-freecad reads.",
    ]
    placed = [
        (
            document.local(part),
            f"{inert(document.objects[part].label)}: fixed at its saved placement",
            partial(component_mesh, assembly, part),
        )
        for part in parts
    ]
    return fixed_draft(label, comments, names, placed, {}, notes)


def _inside_part(container: dict[str, str], objects: dict, name: str) -> bool:
    """Whether an object sits inside another part (a Body's features, a Part's children)."""
    parent = container.get(name)
    while parent is not None:
        if parent in objects and objects[parent].type in PART_TYPES:
            return True
        parent = container.get(parent)
    return False


def _workbench(document: FcDocument) -> str:
    """Which workbench placed a document's parts, from what its objects hold."""
    properties = document.properties
    proxies = [
        (python.get("module", ""), python.get("class", ""))
        for props in properties.values()
        if "Proxy" in props
        for python in props["Proxy"].iter("Python")
    ]
    if any("a2p_Version" in props or "sourceFile" in props for props in properties.values()):
        return "A2plus constraints"
    if any("asm3" in module for module, _ in proxies):
        return "Assembly3 constraints"
    if any(cls == "VariantLink" for _, cls in proxies):
        return "Assembly4 variant links"
    if any(name.startswith("constr_") for name in properties):
        return "old Assembly4 constraints"
    return "their own placements (no assembly)"
