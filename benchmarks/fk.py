"""Batched FK throughput of a 7-DoF arm, side by side with pinocchio and the memory floor.

Run: ``python benchmarks/fk.py [--n 100000]``.  Prints microseconds per configuration for

- cad2sim, every frame of the arm (``mech.fk(Q)``) and one frame of interest
  (``mech.fk(Q, frames=[...])``),
- pinocchio, a per-configuration Python loop on an equivalent URDF that this script writes from the
  same model (the way pinocchio is used from Python),
- the memory floor: the time numpy needs merely to write an output array of the size cad2sim
  returns,

each as the best of several interleaved repetitions, and the ratios the targets are stated in.
"""

from __future__ import annotations

import argparse
import platform
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

import cad2sim
from cad2sim.transforms import invert

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "arm_7dof"
TOOL = "F_8_tcp"


def best_times(actions: dict[str, Callable[[], object]], repeat: int) -> dict[str, float]:
    """Best time of each action over ``repeat`` interleaved rounds, so that machine noise hits
    every contender alike."""
    best = {label: float("inf") for label in actions}
    for _ in range(repeat):
        for label, action in actions.items():
            start = time.perf_counter()
            action()
            best[label] = min(best[label], time.perf_counter() - start)
    return best


def equivalent_urdf(mech: cad2sim.Mechanism) -> str:
    """A URDF of the same arm: link frames at the entering joint frames, joints about their z."""
    model = mech.model
    entering = {1: np.eye(4)}
    for i, j in model.tree:
        entering[j] = model.frame[model.joint[(i, j)].frame(j)].pose
    parts = [f'<robot name="{model.name}">']
    parts += [f'<link name="{link.name}"/>' for link in model.links]

    def origin(T: np.ndarray) -> str:
        R = T[:3, :3]
        # roll-pitch-yaw (URDF fixed axes x-y-z)
        pitch = np.arcsin(-np.clip(R[2, 0], -1, 1))
        roll = np.arctan2(R[2, 1], R[2, 2])
        yaw = np.arctan2(R[1, 0], R[0, 0])
        xyz = " ".join(f"{v:.17g}" for v in T[:3, 3])
        return f'<origin xyz="{xyz}" rpy="{roll:.17g} {pitch:.17g} {yaw:.17g}"/>'

    for i, j in model.tree:
        K = invert(entering[i]) @ entering[j]
        parts.append(
            f'<joint name="J_{i}_{j}" type="revolute"><parent link="{model.link[i].name}"/>'
            f'<child link="{model.link[j].name}"/>{origin(K)}<axis xyz="0 0 1"/>'
            '<limit lower="-7" upper="7" effort="1" velocity="1"/></joint>'
        )
    for frame in model.frames:
        parts.append(f'<link name="{frame.name}"/>')
        parts.append(
            f'<joint name="fix_{frame.name}" type="fixed">'
            f'<parent link="{model.link[frame.link].name}"/><child link="{frame.name}"/>'
            f"{origin(invert(entering[frame.link]) @ frame.pose)}</joint>"
        )
    parts.append("</robot>")
    return "\n".join(parts)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100_000, help="configurations per batch")
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    n = args.n

    mech = cad2sim.load(EXAMPLE)
    rng = np.random.default_rng(0)
    Q = rng.uniform(mech.limits[:, 0], mech.limits[:, 1], size=(n, mech.dof))
    n_frames = len(mech.frames)

    all_frames = f"cad2sim fk, all {n_frames} frames"
    one_frame = f"cad2sim fk, one frame ({TOOL})"
    floor_all = f"memory floor, {n_frames} frames"
    floor_one = "memory floor, one frame"
    pin_loop = f"pinocchio loop, one frame ({TOOL})"
    actions: dict[str, Callable[[], object]] = {
        all_frames: lambda: mech.fk(Q),
        one_frame: lambda: mech.fk(Q, frames=[TOOL]),
        floor_all: lambda: np.full((n_frames, n, 4, 4), 1.0),
        floor_one: lambda: np.full((n, 4, 4), 1.0),
    }
    sample = Q[: min(n, 20_000)]  # the Python loop is slow: time a slice, scale to N
    error = None
    try:
        import pinocchio as pin
    except ImportError:
        print("pinocchio not installed (pip install 'cad2sim[verify]'): its row is skipped")
    else:
        with tempfile.TemporaryDirectory() as tmp:
            urdf = Path(tmp) / "arm.urdf"
            urdf.write_text(equivalent_urdf(mech))
            model = pin.buildModelFromUrdf(str(urdf))
        data = model.createData()
        frame_id = model.getFrameId(TOOL)
        out = np.empty((len(sample), 4, 4))

        def loop() -> None:
            for k, q in enumerate(sample):
                pin.forwardKinematics(model, data, q)
                out[k] = pin.updateFramePlacement(model, data, frame_id).homogeneous

        actions[pin_loop] = loop
        pin.forwardKinematics(model, data, Q[0])
        check = pin.updateFramePlacement(model, data, frame_id).homogeneous
        error = np.abs(check - mech.fk(Q[0], frames=[TOOL])[TOOL]).max()
    best = best_times(actions, args.repeat)
    if pin_loop in best:
        best[pin_loop] *= n / len(sample)

    print(
        f"cad2sim {cad2sim.__version__}, numpy {np.__version__}, N = {n}, "
        f"{platform.processor() or platform.machine()}, python {platform.python_version()}"
    )
    for label, seconds in best.items():
        print(f"  {label:<42} {seconds / n * 1e6:9.3f} us/config")
    print(
        f"  all frames / memory floor:          {best[all_frames] / best[floor_all]:6.2f}"
        f"  (target <= 3)"
    )
    if pin_loop in best:
        print(
            f"  pinocchio loop / cad2sim one frame: {best[pin_loop] / best[one_frame]:6.1f}"
            f"  (target >= 2; pinocchio and cad2sim agree to {error:.1e})"
        )


if __name__ == "__main__":
    main()
