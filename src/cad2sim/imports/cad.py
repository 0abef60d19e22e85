"""What every CAD draft shares (FreeCAD, STEP): the CAD's units, meshes only with OpenCASCADE,
and the draft of parts fixed where the CAD placed them (for CAD that holds no joints)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from cad2sim.ground.transforms import Array
from cad2sim.imports.draft import Draft, Entry, MeshMaker
from cad2sim.io.cad.occ import ocp_available

CAD_UNITS = {"length": "mm", "angle": "deg", "mass": "kg"}


def cad_meshes(meshes: dict[str, list[MeshMaker]], notes: list[str]) -> dict[str, list[MeshMaker]]:
    """The links' mesh makers where OpenCASCADE can tessellate them, else none and a note."""
    if ocp_available():
        return meshes
    notes.append("OpenCASCADE is not installed: no meshes (pip install 'cad2sim[cad]')")
    return {}


def fixed_draft(
    label: str,
    header: list[str],
    names: list[str],
    parts: Sequence[tuple[Array, str, MeshMaker]],
    interest: Mapping[str, Array],
    notes: list[str],
) -> Draft:
    """A draft whose links 2.. are fixed to link 1 (``names[0]``) at their saved poses.
    ``parts``: (pose in mm, comment, mesh maker) of links 2..; ``interest``: frames of interest
    (mm)."""
    frames: dict[str, Array] = {}
    joints = []
    for k, (pose, remark, _) in enumerate(parts, start=2):
        frames[f"F_1_{k}_1"] = frames[f"F_1_{k}_{k}"] = pose
        joints.append(Entry(f"1-{k}", {"type": "fixed"}, remark))
    frames.update(interest)
    meshes = {names[k - 1]: [make] for k, (_, _, make) in enumerate(parts, start=2)}
    return Draft(
        names[0],
        dict(CAD_UNITS),
        header,
        [Entry(k, name) for k, name in enumerate(names, start=1)],
        joints,
        frames,
        tree=[f"1-{k}" for k in range(2, len(names) + 1)],
        decide={
            f"joints.1-{k}": f"GUESSED fixed ({remark}): give it its joint"
            for k, (_, remark, _) in enumerate(parts, start=2)
        },
        meshes=cad_meshes(meshes, notes),
        notes=notes,
        label=label,
    )
