"""The engines that load each format, driven to given configurations.

URDF: pinocchio.  MJCF: MuJoCo.  Each takes the exported file and cad2sim's full configurations
and returns the world pose of every link body and frame of interest the engine computes.
Engine joint values are cad2sim's variables (times a screw slide's lead / 2π), set by joint name.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from cad2sim.errors import Cad2SimError
from cad2sim.export.structure import Structure
from cad2sim.transforms import Array, from_rt


class Engine(Protocol):
    """What verify needs of an engine: its name, whether it is installed, and the poses it
    computes from an exported file."""

    name: str
    install: str  # how to get it when it is missing

    def available(self) -> bool: ...

    def poses(
        self, path: Path, structure: Structure, full: Array, variables: list[str]
    ) -> EnginePoses: ...


@dataclass
class EnginePoses:
    poses: dict[str, Array]  # body or frame name -> (N, 4, 4)


def engine_values(structure: Structure, full: Array, variables: list[str]) -> dict[str, Array]:
    """Each engine joint's value (N,) for full cad2sim configurations (N, variables)."""
    index = {name: n for n, name in enumerate(variables)}
    return {
        j.name: j.multiplier * full[:, index[j.variable]]
        for j in structure.joints
        if j.variable is not None
    }


class Pinocchio:
    name = "pinocchio"
    install = "pinocchio is not installed: pip install pin (or 'cad2sim[verify]')"

    @staticmethod
    def available() -> bool:
        return importlib.util.find_spec("pinocchio") is not None

    @staticmethod
    def poses(path: Path, structure: Structure, full: Array, variables: list[str]) -> EnginePoses:
        import pinocchio as pin

        model = pin.buildModelFromUrdf(str(path))
        data = model.createData()
        values = engine_values(structure, full, variables)
        names = [b.name for b in structure.bodies if b.link is not None]
        names += [f.name for f in structure.frames]
        ids = {name: model.getFrameId(name) for name in names}
        missing = [n for n, i in ids.items() if i >= model.nframes]
        if missing:
            raise Cad2SimError(f"pinocchio found no frames {', '.join(missing)} in {path.name}")
        out = {name: np.empty((len(full), 4, 4)) for name in names}
        for n in range(len(full)):
            q = pin.neutral(model)
            for joint_id in range(1, model.njoints):
                joint = model.joints[joint_id]
                value = values[model.names[joint_id]][n]
                if joint.nq == 2:  # continuous joint: (cos, sin)
                    q[joint.idx_q : joint.idx_q + 2] = np.cos(value), np.sin(value)
                else:
                    q[joint.idx_q] = value
            pin.framesForwardKinematics(model, data, q)
            for name, frame_id in ids.items():
                out[name][n] = data.oMf[frame_id].homogeneous
        return EnginePoses(out)


class MuJoCo:
    name = "mujoco"
    install = "MuJoCo is not installed: pip install mujoco (or 'cad2sim[verify]')"

    @staticmethod
    def available() -> bool:
        return importlib.util.find_spec("mujoco") is not None

    @staticmethod
    def poses(path: Path, structure: Structure, full: Array, variables: list[str]) -> EnginePoses:
        import mujoco

        model = mujoco.MjModel.from_xml_path(str(path))
        data = mujoco.MjData(model)
        values = engine_values(structure, full, variables)
        addresses = {name: model.joint(name).qposadr[0] for name in values}
        bodies = [b.name for b in structure.bodies if b.link is not None]
        out = {name: np.empty((len(full), 4, 4)) for name in bodies}
        out.update({f.name: np.empty((len(full), 4, 4)) for f in structure.frames})
        for n in range(len(full)):
            for name, address in addresses.items():
                data.qpos[address] = values[name][n]
            mujoco.mj_kinematics(model, data)
            for name in bodies:
                body = data.body(name)
                out[name][n] = from_rt(body.xmat.reshape(3, 3), body.xpos)
            for frame in structure.frames:
                site = data.site(frame.name)
                out[frame.name][n] = from_rt(site.xmat.reshape(3, 3), site.xpos)
        return EnginePoses(out)


class Drake:
    name = "drake"
    install = "Drake is not installed: pip install drake (or 'cad2sim[verify]')"

    @staticmethod
    def available() -> bool:
        return importlib.util.find_spec("pydrake") is not None

    @staticmethod
    def poses(path: Path, structure: Structure, full: Array, variables: list[str]) -> EnginePoses:
        import xml.etree.ElementTree as ET

        from pydrake.multibody.parsing import Parser
        from pydrake.multibody.plant import MultibodyPlant

        from cad2sim.export.sdf import CUT_PREFIX

        # Drake's MultibodyPlant takes trees only: load the file without its loop-closing joints
        root = ET.parse(path).getroot()
        model_node = root.find("model")
        assert model_node is not None, f"{path.name} has no <model>"  # we wrote it
        for joint in list(model_node.findall("joint")):
            if joint.get("name", "").startswith(CUT_PREFIX):
                model_node.remove(joint)
        plant = MultibodyPlant(0.0)
        parser = Parser(plant)
        parser.SetStrictParsing()  # Drake's warnings about the file are errors
        parser.package_map().PopulateFromFolder(path.parent)
        tree_only = path.with_name(f".{path.stem}.tree.sdf")
        ET.ElementTree(root).write(tree_only)
        try:
            parser.AddModels(tree_only)
        finally:
            tree_only.unlink()
        plant.Finalize()
        context = plant.CreateDefaultContext()
        values = engine_values(structure, full, variables)
        joints = {name: plant.GetJointByName(name) for name in values}
        bodies = [b.name for b in structure.bodies if b.link is not None]
        frames = {f.name: plant.GetFrameByName(f.name) for f in structure.frames}
        out = {name: np.empty((len(full), 4, 4)) for name in [*bodies, *frames]}
        for n in range(len(full)):
            q = plant.GetPositions(context)
            for name, joint in joints.items():
                q[joint.position_start()] = values[name][n]
            plant.SetPositions(context, q)
            for name in bodies:
                out[name][n] = plant.EvalBodyPoseInWorld(
                    context, plant.GetBodyByName(name)
                ).GetAsMatrix4()
            for name, frame in frames.items():
                out[name][n] = frame.CalcPoseInWorld(context).GetAsMatrix4()
        return EnginePoses(out)


class OpenRaveReader:
    """cad2sim's strict reader of OpenRAVE XML (OpenRAVE itself is not installable here)."""

    name = "cad2sim strict OpenRAVE reader"
    install = ""  # part of cad2sim

    @staticmethod
    def available() -> bool:
        return True

    @staticmethod
    def poses(path: Path, structure: Structure, full: Array, variables: list[str]) -> EnginePoses:
        from cad2sim.verify.openrave import read_openrave

        robot = read_openrave(path)
        values = engine_values(structure, full, variables)
        active = {j.name: values[j.name] for j in robot.joints if j.active}
        poses = robot.fk(active)
        out = {name: np.asarray(T) for name, T in poses.items()}
        for manipulator in robot.manipulators:  # end-effector frames: effector body · tool
            out[manipulator.name] = poses[manipulator.effector] @ manipulator.tool
        return EnginePoses(out)


ENGINES: dict[str, Engine] = {  # by name; cad2sim.export.FORMATS says which loads which format
    "pinocchio": Pinocchio(),
    "mujoco": MuJoCo(),
    "drake": Drake(),
    "openrave-reader": OpenRaveReader(),
}
