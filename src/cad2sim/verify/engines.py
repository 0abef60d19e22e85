"""The engines that load each format, driven to given configurations and states.

URDF: pinocchio.  MJCF: MuJoCo.  SDFormat: Drake.  Each takes the exported file and cad2sim's
full configurations and returns the world pose of every link body and frame of interest the
engine computes; and, for the inertials, its spanning tree's joint forces (inverse dynamics)
and mass matrix at given states.  Engine joint values are cad2sim's variables (times a screw
slide's lead / 2π), set by joint name; rates and accelerations the same way.  Bodies written
with the placeholder inertial (links without dynamics, the massless bodies inside multi-axis
joints) are made massless in the engine first: cad2sim's own dynamics has no such mass.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from cad2sim.export.structure import Structure
from cad2sim.ground.errors import Cad2SimError
from cad2sim.ground.transforms import Array, from_rt


class Engine(Protocol):
    """What verify needs of an engine: its name, whether it is installed, and the poses it
    computes from an exported file."""

    name: str
    install: str  # how to get it when it is missing

    def available(self) -> bool: ...

    def poses(
        self, path: Path, structure: Structure, full: Array, variables: list[str]
    ) -> EnginePoses: ...

    def dynamics(self, path: Path, structure: Structure, states: States) -> EngineDynamics | None:
        """The tree's inverse dynamics and mass matrix in ``states.joints`` order; None when
        the engine computes no dynamics."""
        ...


@dataclass
class EnginePoses:
    poses: dict[str, Array]  # body or frame name -> (N, 4, 4)


@dataclass(frozen=True)
class States:
    """Where verify asks an engine for dynamics: engine joint values, rates and accelerations
    (name -> (N,)), gravity (m/s², world), the joint order of the answer, and the bodies
    written with the placeholder inertial."""

    values: dict[str, Array]
    rates: dict[str, Array]
    accelerations: dict[str, Array]
    gravity: Array
    joints: list[str]
    placeholders: frozenset[str]


@dataclass(frozen=True)
class EngineDynamics:
    forces: Array  # (N, joints): N m or N, the tree's inverse dynamics, gravity included
    mass: Array  # (N, joints, joints)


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

    @staticmethod
    def dynamics(path: Path, structure: Structure, states: States) -> EngineDynamics:
        import pinocchio as pin

        from cad2sim.export.assets import TINY_INERTIA, TINY_MASS

        model = pin.buildModelFromUrdf(str(path))
        model.gravity.linear = np.asarray(states.gravity, dtype=float)
        placeholder = pin.Inertia(TINY_MASS, np.zeros(3), np.eye(3) * TINY_INERTIA)
        for body in structure.bodies:  # the URDF holds placeholders of link bodies only
            if body.name in states.placeholders and body.link is not None:
                frame = model.frames[model.getFrameId(body.name, pin.BODY)]
                held = model.inertias[frame.parentJoint].toDynamicParameters()
                rest = held - frame.placement.act(placeholder).toDynamicParameters()
                model.inertias[frame.parentJoint] = (
                    pin.Inertia.FromDynamicParameters(rest)
                    if rest[0] > TINY_MASS * 1e-6
                    else pin.Inertia.Zero()
                )
        data = model.createData()
        joints = [model.joints[model.getJointId(name)] for name in states.joints]
        count = len(next(iter(states.values.values()))) if states.values else 0
        forces = np.empty((count, len(joints)))
        mass = np.empty((count, len(joints), len(joints)))
        columns = [joint.idx_v for joint in joints]
        for n in range(count):
            q, v, a = pin.neutral(model), np.zeros(model.nv), np.zeros(model.nv)
            for joint, name in zip(joints, states.joints, strict=True):
                value = states.values[name][n]
                if joint.nq == 2:  # continuous joint: (cos, sin)
                    q[joint.idx_q : joint.idx_q + 2] = np.cos(value), np.sin(value)
                else:
                    q[joint.idx_q] = value
                v[joint.idx_v] = states.rates[name][n]
                a[joint.idx_v] = states.accelerations[name][n]
            forces[n] = pin.rnea(model, data, q, v, a)[columns]
            M = pin.crba(model, data, q)
            M = np.triu(M) + np.triu(M, 1).T
            mass[n] = M[np.ix_(columns, columns)]
        return EngineDynamics(forces, mass)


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

    @staticmethod
    def dynamics(path: Path, structure: Structure, states: States) -> EngineDynamics:
        """mj_fullM and mj_rne (with the accelerations): the tree's, the loops' equality
        constraints aside."""
        import mujoco

        model = mujoco.MjModel.from_xml_path(str(path))
        model.opt.gravity[:] = states.gravity
        for name in states.placeholders:  # bodies inside joint chains are not MJCF bodies
            if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name) >= 0:
                model.body(name).mass[:] = 0.0
                model.body(name).inertia[:] = 0.0
        data = mujoco.MjData(model)
        qpos = [model.joint(name).qposadr[0] for name in states.joints]
        dofs = [model.joint(name).dofadr[0] for name in states.joints]
        count = len(next(iter(states.values.values()))) if states.values else 0
        forces = np.empty((count, len(dofs)))
        mass = np.empty((count, len(dofs), len(dofs)))
        full_M = np.zeros((model.nv, model.nv))
        result = np.zeros(model.nv)
        for n in range(count):
            data.qvel[:] = 0.0
            for name, address, dof in zip(states.joints, qpos, dofs, strict=True):
                data.qpos[address] = states.values[name][n]
                data.qvel[dof] = states.rates[name][n]
            mujoco.mj_forward(model, data)
            data.qacc[:] = 0.0
            for name, dof in zip(states.joints, dofs, strict=True):
                data.qacc[dof] = states.accelerations[name][n]
            mujoco.mj_rne(model, data, 1, result)
            if hasattr(data, "qM"):  # MuJoCo 3: the packed matrix is passed
                mujoco.mj_fullM(model, full_M, data.qM)
            else:  # MuJoCo 4 reads it from the data
                mujoco.mj_fullM(model, data, full_M)
            forces[n] = result[dofs]
            mass[n] = full_M[np.ix_(dofs, dofs)]
        return EngineDynamics(forces, mass)


class Drake:
    name = "drake"
    install = "Drake is not installed: pip install drake (or 'cad2sim[verify]')"

    @staticmethod
    def available() -> bool:
        return importlib.util.find_spec("pydrake") is not None

    @staticmethod
    def _tree_plant(path: Path) -> Any:
        """The SDF's MultibodyPlant, finalized; Drake's plant takes trees only, so the file is
        loaded without its loop-closing joints."""
        import xml.etree.ElementTree as ET

        from pydrake.multibody.parsing import Parser
        from pydrake.multibody.plant import MultibodyPlant

        from cad2sim.export.sdf import CUT_PREFIX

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
        return plant

    @staticmethod
    def poses(path: Path, structure: Structure, full: Array, variables: list[str]) -> EnginePoses:
        plant = Drake._tree_plant(path)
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

    @staticmethod
    def dynamics(path: Path, structure: Structure, states: States) -> EngineDynamics:
        """CalcMassMatrix, and CalcInverseDynamics less CalcGravityGeneralizedForces (Drake's
        inverse dynamics leaves gravity to applied forces)."""
        from pydrake.multibody.tree import MultibodyForces, SpatialInertia

        plant = Drake._tree_plant(path)
        plant.mutable_gravity_field().set_gravity_vector(np.asarray(states.gravity, float))
        context = plant.CreateDefaultContext()
        for name in states.placeholders:
            plant.GetBodyByName(name).SetSpatialInertiaInBodyFrame(context, SpatialInertia.Zero())
        joints = [plant.GetJointByName(name) for name in states.joints]
        positions = [joint.position_start() for joint in joints]
        columns = [joint.velocity_start() for joint in joints]
        count = len(next(iter(states.values.values()))) if states.values else 0
        forces = np.empty((count, len(joints)))
        mass = np.empty((count, len(joints), len(joints)))
        applied = MultibodyForces(plant)
        for n in range(count):
            q, v = plant.GetPositions(context), np.zeros(plant.num_velocities())
            a = np.zeros(plant.num_velocities())
            for name, position, column in zip(states.joints, positions, columns, strict=True):
                q[position] = states.values[name][n]
                v[column] = states.rates[name][n]
                a[column] = states.accelerations[name][n]
            plant.SetPositions(context, q)
            plant.SetVelocities(context, v)
            tau = plant.CalcInverseDynamics(context, a, applied)
            tau = tau - plant.CalcGravityGeneralizedForces(context)
            forces[n] = tau[columns]
            mass[n] = plant.CalcMassMatrix(context)[np.ix_(columns, columns)]
        return EngineDynamics(forces, mass)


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

    @staticmethod
    def dynamics(path: Path, structure: Structure, states: States) -> None:
        """OpenRAVE's ComputeInverseDynamics would need OpenRAVE, not installable here."""
        return None


ENGINES: dict[str, Engine] = {  # by name; cad2sim.export.FORMATS says which loads which format
    "pinocchio": Pinocchio(),
    "mujoco": MuJoCo(),
    "drake": Drake(),
    "openrave-reader": OpenRaveReader(),
}
