"""The engines that load each format, driven to given configurations.

URDF: pinocchio.  MJCF: MuJoCo.  Each takes the exported file and cad2sim's full configurations
and returns the world pose of every link body and frame of interest the engine computes.
Engine joint values are cad2sim's variables (times a screw slide's lead / 2π), set by joint name.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cad2sim.errors import Cad2SimError
from cad2sim.export.structure import Structure
from cad2sim.transforms import Array, from_rt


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


ENGINES = {"urdf": Pinocchio, "mjcf": MuJoCo}
