"""The URDF robots of example-robot-data (BSD, a pip dependency of the test extra) and the
round trip the tests and benchmarks/urdf_import.py run on each: import-urdf, then every link's
pose in cad2sim beside pinocchio on the original URDF, and pinocchio on cad2sim's URDF export."""

from __future__ import annotations

import site
from pathlib import Path

import numpy as np
import pinocchio as pin

import cad2sim
from cad2sim.export import export
from cad2sim.export.names import export_names
from cad2sim.imports.robot import plan_robot
from cad2sim.io.robots.urdf import urdf_record

# robots of the collection that are no mechanism, and what import-urdf says
NO_MECHANISM = {
    "quadrotor_base.urdf": "1 link.s. and no joint",  # a floating body alone
    "ur3.urdf": "0 link.s. and no joint",  # an empty <robot> left by xacro
}


def collection() -> list[Path]:
    """Every URDF of example-robot-data."""
    for base in site.getsitepackages():
        root = Path(base) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if root.is_dir():
            return sorted(root.glob("*/*/*.urdf"))
    return []


def link_poses_in_pinocchio(
    urdf: Path, mech: cad2sim.Mechanism, full: np.ndarray, names: dict[str, str]
) -> dict:
    """Every body frame of ``urdf`` in pinocchio at the joint values of cad2sim's ``full``
    configurations (a continuous joint as its cos and sin), by link name; ``names``: the
    model's joint name -> the URDF's."""
    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    value = {}
    for joint in mech.model.joints:
        for variable in joint.variables:
            value[names.get(joint.name, joint.name)] = mech.variables.index(variable.name)
    out: dict[str, list[np.ndarray]] = {}
    bodies = [f for f in model.frames if f.type == pin.FrameType.BODY]
    for row in full:
        q = pin.neutral(model)
        for k in range(1, model.njoints):
            name, joint = model.names[k], model.joints[k]
            if name not in value:
                continue
            x = row[value[name]]
            if joint.nq == 2:
                q[joint.idx_q : joint.idx_q + 2] = np.cos(x), np.sin(x)
            else:
                q[joint.idx_q] = x
        pin.framesForwardKinematics(model, data, q)
        for frame in bodies:
            out.setdefault(frame.name, []).append(
                data.oMf[model.getFrameId(frame.name, pin.FrameType.BODY)].homogeneous
            )
    return {name: np.array(T) for name, T in out.items()}


def configurations(mech: cad2sim.Mechanism, n: int, rng: np.random.Generator) -> np.ndarray:
    lower = np.where(np.isfinite(mech.limits[:, 0]), mech.limits[:, 0], -np.pi)
    upper = np.where(np.isfinite(mech.limits[:, 1]), mech.limits[:, 1], np.pi)
    return rng.uniform(lower, upper, size=(n, mech.dof))


def round_trip(urdf: Path, folder: Path, n: int = 200) -> tuple[float, float]:
    """The worst pose error (m and rotation entries together) of every link: cad2sim's FK of
    the model imported into ``folder`` beside pinocchio on ``urdf``, and pinocchio on cad2sim's
    URDF export of it beside the same."""
    mech = cad2sim.load(folder, kernel="numpy")
    draft = plan_robot(urdf_record(urdf))
    key_of = {f"{j.key[0]}-{j.key[1]}": j.name for j in mech.model.joints}
    original = {key_of[key]: name for name, key in draft.joint_keys.items()}
    Q = configurations(mech, n, np.random.default_rng(0))
    full = mech.solve(Q)
    expected = link_poses_in_pinocchio(urdf, mech, full, original)
    poses = mech.fk(Q)
    exported = export(mech, "urdf", folder.parent / f"{folder.name}-urdf").main["urdf"]
    again = link_poses_in_pinocchio(exported, mech, full, {})
    names = export_names(mech.model)
    exported_link = {link.name: names.link[link.index] for link in mech.model.links}
    direct = through_export = 0.0
    for link, frame in draft.link_frames.items():
        got = np.broadcast_to(np.eye(4), (len(Q), 4, 4)) if frame == "F_world" else poses[frame]
        direct = max(direct, float(np.abs(got - expected[link]).max()))
        # in the export a link's frame is its body frame; a kept URDF link frame is a link too
        exported_as = frame if frame in again else exported_link[draft.link_names[link]]
        through_export = max(
            through_export, float(np.abs(again[exported_as] - expected[link]).max())
        )
    return direct, through_export
