"""``<name>.loops.yaml``: the closures a tree format cannot express, for tools that close loops at
run time (the cut joint, its two frames in their links, inputs, passive joints, solver)."""

from __future__ import annotations

from pathlib import Path

import yaml

from cad2sim.export.structure import Structure, engine_joint_names
from cad2sim.export.xml import number
from cad2sim.model.model import Model, Substructure


def write_sidecar(
    model: Model, structure: Structure, path: Path, substructures: list[Substructure]
) -> None:
    joint_name = engine_joint_names(structure)
    loops = []
    for sub in substructures:
        cuts = []
        for cut in structure.cuts:
            if cut.joint.key not in sub.cut_joints:
                continue
            cuts.append(
                {
                    "joint": cut.name,
                    "type": cut.joint.type,
                    "link_a": cut.body_a,
                    "frame_in_a": [[float(number(v)) for v in row] for row in cut.T_a_frame[:3]],
                    "link_b": cut.body_b,
                    "frame_in_b": [[float(number(v)) for v in row] for row in cut.T_b_frame[:3]],
                    "closed_when": "the two frames coincide up to the joint's own motion "
                    "about/along their common z axis",
                }
            )
        loops.append(
            {
                "name": sub.name,
                "inputs": [joint_name[v] for v in sub.inputs],
                "passive": [joint_name[v] for v in sub.passive if v in joint_name],
                "cut_joints": cuts,
                "solver": sub.solver_label,
            }
        )
    document = {"model": model.name, "units": "m, rad; frames as 3x4 [R | p] rows", "loops": loops}
    path.write_text(
        "# Closed loops of this model that the exported file cannot express.\n"
        + yaml.safe_dump(document, sort_keys=False)
    )
