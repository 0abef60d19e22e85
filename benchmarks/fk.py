"""FK and Jacobians of a 7-DoF arm from Python: cad2sim's numpy and compiled paths beside
pinocchio, in one process, with the targets of issue 23.

Run: ``python benchmarks/fk.py``.  Prints, each as the best of interleaved repetitions,

- single calls: the lean ``mech.fk(q, frame=tool)`` (one (4, 4) array), the dict-returning
  ``mech.fk(q, frames=[tool])`` and ``mech.jacobian(q, tool)``, next to pinocchio's
  ``forwardKinematics`` + ``updateFramePlacement`` and ``computeFrameJacobian`` from Python on
  an equivalent URDF this script writes;
- batches of 1e2, 1e4 and 1e6 configurations, one frame, on ONE thread (the SIMD rate in
  ns/config) and on every core, next to pinocchio's Python loop;
- all frames of a batch next to the time numpy needs merely to write an output that size, into
  a new array and (``out=``) into the same memory each time;
- the four-bar and the palletizer (closed loops) single and batched, and the loops that only
  Newton's method solves (rssr, v4_engine).

The machine's load is printed first: the ratios mean little on a busy machine.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

import cad2sim
from cad2sim.codegen import kernel
from cad2sim.ground.transforms import invert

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


def per_call(action: Callable[[], object], calls: int = 2000, repeat: int = 5) -> float:
    """Best seconds per call of ``action`` over ``repeat`` rounds of ``calls`` calls."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(calls):
            action()
        best = min(best, (time.perf_counter() - start) / calls)
    return best


def pinocchio_model(mech: cad2sim.Mechanism):  # -> (model, data, frame id) or None
    try:
        import pinocchio as pin
    except ImportError:
        print("pinocchio not installed (pip install 'cad2sim[verify]'): its rows are skipped")
        return None
    with tempfile.TemporaryDirectory() as tmp:
        urdf = Path(tmp) / "arm.urdf"
        urdf.write_text(equivalent_urdf(mech))
        model = pin.buildModelFromUrdf(str(urdf))
    return model, model.createData(), model.getFrameId(TOOL)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    numpy_path = cad2sim.load(EXAMPLE, kernel="numpy")
    compiled = cad2sim.Mechanism(numpy_path.model, kernel="auto")
    compiled.compile()
    rng = np.random.default_rng(0)
    limits = numpy_path.limits
    Q = rng.uniform(limits[:, 0], limits[:, 1], size=(1_000_000, numpy_path.dof))
    pinocchio = pinocchio_model(numpy_path)
    lanes = compiled.backend.lanes if compiled.backend else 0
    print(
        f"cad2sim {cad2sim.__version__}, numpy {np.__version__}, arm_7dof "
        f"({numpy_path.dof} DoF, {len(numpy_path.frames)} frames), "
        f"{platform.processor() or platform.machine()}, python {platform.python_version()}, "
        f"{kernel.CORES} cores, SIMD {lanes} doubles, load {os.getloadavg()[0]:.2f}"
    )

    print("single configuration, us per call          numpy   compiled  pinocchio  target")
    q = Q[0]
    rows = {
        f"fk(q, frame={TOOL})": (
            lambda: numpy_path.fk(q, frame=TOOL),
            lambda: compiled.fk(q, frame=TOOL),
        ),
        f"fk(q, frames=[{TOOL}]) (a dict)": (
            lambda: numpy_path.fk(q, frames=[TOOL]),
            lambda: compiled.fk(q, frames=[TOOL]),
        ),
        f"jacobian(q, {TOOL})": (
            lambda: numpy_path.jacobian(q, TOOL),
            lambda: compiled.jacobian(q, TOOL),
        ),
    }
    peers: list[Callable[[], object] | None] = [None, None, None]
    if pinocchio is not None:
        import pinocchio as pin

        model, data, frame = pinocchio

        def pin_fk() -> object:
            pin.forwardKinematics(model, data, q)
            return pin.updateFramePlacement(model, data, frame).homogeneous

        def pin_jacobian() -> object:
            return pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)

        peers = [pin_fk, pin_fk, pin_jacobian]
        agree = np.abs(pin_fk() - compiled.fk(q, frame=TOOL)).max()
        print(f"  (pinocchio and cad2sim agree to {agree:.1e} m)")
    for (label, (slow, fast)), peer in zip(rows.items(), peers, strict=True):
        times = [per_call(slow, 200), per_call(fast), per_call(peer) if peer else float("nan")]
        ratio = times[1] / times[2]
        print(
            f"  {label:<38} {times[0] * 1e6:8.2f} {times[1] * 1e6:9.2f} {times[2] * 1e6:10.2f}"
            f"  compiled/pinocchio {ratio:.2f}x (target <= 1.5)"
        )

    print(
        "batch, one frame, us per configuration     numpy  1 thread  all cores  pinocchio  "
        "pin/1 thread"
    )
    for n in (100, 10_000, 1_000_000):
        batch_row(numpy_path, compiled, pinocchio, Q[:n], args.repeat if n < 1_000_000 else 2)

    n, count = 100_000, len(numpy_path.frames)
    batch = Q[:n]
    poses = np.empty((n, count, 4, 4))
    best = best_times(
        {
            "numpy": lambda: numpy_path.fk(batch),
            "compiled": lambda: compiled.fk(batch),
            "floor": lambda: np.full((n, count, 4, 4), 1.0),
            "compiled out=": lambda: compiled.fk(batch, out=poses),
            "floor out=": lambda: poses.fill(1.0),
        },
        args.repeat,
    )
    us = {label: seconds / n * 1e6 for label, seconds in best.items()}
    print(
        f"batch, all {count} frames, N = {n:,}, us/config: numpy {us['numpy']:.3f}; compiled "
        f"{us['compiled']:.3f} vs writing a new output {us['floor']:.3f} "
        f"({us['compiled'] / us['floor']:.2f}x); out= {us['compiled out=']:.3f} vs filling it "
        f"{us['floor out=']:.3f} ({us['compiled out='] / us['floor out=']:.2f}x) (target <= 1.3)"
    )

    print("closed loops, compiled (numpy)              single us   batch of 1e5 us/config")
    for example, frame in (("fourbar", "F_4_output"), ("palletizer", None)):
        loop_row(example, frame, n, rng, args.repeat)
    print("closed loops without a closed form (Newton's method in the C)")
    for example in ("rssr", "v4_engine"):
        loop_row(example, None, n // 10, rng, args.repeat, target="")


def one_thread(action: Callable[[], object]) -> Callable[[], object]:
    """``action`` with the kernel's batches kept on one core."""

    def run() -> object:
        cores, kernel.CORES = kernel.CORES, 1
        try:
            return action()
        finally:
            kernel.CORES = cores

    return run


def batch_row(numpy_path, compiled, pinocchio, batch: np.ndarray, repeat: int) -> None:
    """One frame of a batch: numpy, compiled on one thread and on all, and pinocchio's Python
    loop (on a slice)."""
    n = len(batch)
    sample = batch[:20_000]  # the Python loop is slow: time a slice, scale to N
    actions: dict[str, Callable[[], object]] = {
        "numpy": lambda: numpy_path.fk(batch, frames=[TOOL]),
        "one": one_thread(lambda: compiled.fk(batch, frames=[TOOL])),
        "all": lambda: compiled.fk(batch, frames=[TOOL]),
    }
    if pinocchio is not None:
        import pinocchio as pin

        model, data, frame = pinocchio
        out = np.empty((len(sample), 4, 4))

        def loop() -> None:
            for k, row in enumerate(sample):
                pin.forwardKinematics(model, data, row)
                out[k] = pin.updateFramePlacement(model, data, frame).homogeneous

        actions["pinocchio"] = loop
    best = best_times(actions, repeat)
    us = {label: seconds / n * 1e6 for label, seconds in best.items()}
    peer = us["pinocchio"] * n / len(sample) if "pinocchio" in us else float("nan")
    print(
        f"  N = {n:<36,} {us['numpy']:8.3f} {us['one']:9.3f} {us['all']:10.3f} {peer:10.3f}  "
        f"{peer / us['one']:6.1f}x (target >= 10); SIMD {us['one'] * 1e3:.0f} ns/config"
    )


def loop_row(
    example: str,
    frame: str | None,
    n: int,
    rng,
    repeat: int,
    target: str = "   targets: single <= 3 us, batch <= 0.2 us/config",
) -> None:
    """A closed-loop example: single call and a batch, compiled and numpy."""
    slow = cad2sim.load(EXAMPLE.parent / example, kernel="numpy")
    fast = cad2sim.Mechanism(slow.model, kernel="auto")
    fast.compile()
    tool = frame or slow.frames[-1]
    batch = slow.sample(n, rng)
    one = batch[0]
    single = [per_call(lambda: fast.fk(one, frame=tool)), per_call(lambda: slow.fk(one), 100)]
    best = best_times(
        {
            "compiled": lambda: fast.fk(batch, frame=tool),
            "numpy": lambda: slow.fk(batch, frame=tool),
        },
        repeat,
    )
    print(
        f"  {example + ' ' + tool:<38} {single[0] * 1e6:6.2f} ({single[1] * 1e6:.0f})"
        f"   {best['compiled'] / n * 1e6:8.3f} ({best['numpy'] / n * 1e6:.3f}){target}"
    )


if __name__ == "__main__":
    main()
