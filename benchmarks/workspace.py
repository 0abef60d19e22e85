"""Workspace-map throughput: the run on this machine against the compiled kernel's own FK +
Jacobian rate, and the same run through a 2-worker local Dask cluster, side by side.

Run: ``python benchmarks/workspace.py [--samples 1e7] [--full]``.  The robot is the KUKA iiwa of
pybullet's data (``pip install pybullet``; its ``kuka_iiwa/model.urdf``, imported with
``cad2sim import-urdf``), else the shipped 7-DoF example, said so.  ``--full`` also maps the
iiwa at 1e8 samples and 10 mm voxels and states the time.  Prints

- the single-core rate of the compiled kernel's FK + Jacobian of the tool (one thread);
- the threaded run's samples/s and its share of cores x that rate (target: at least 80 %);
- the 2-worker local cluster's samples/s and its overhead over the threaded run (aim: 15 %).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import tempfile
import time
from pathlib import Path

import numpy as np

import cad2sim
from cad2sim.codegen import kernel

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def robot(folder: Path) -> tuple[cad2sim.Mechanism, str, str]:
    """The iiwa (imported into ``folder``) or the 7-DoF example, its tool frame and a name."""
    spec = importlib.util.find_spec("pybullet_data")
    if spec is not None and spec.submodule_search_locations:
        urdf = Path(next(iter(spec.submodule_search_locations))) / "kuka_iiwa" / "model.urdf"
        if urdf.is_file():
            cad2sim.import_urdf(urdf, folder / "iiwa")
            mech = cad2sim.load(folder / "iiwa")
            return mech, mech.frames[-1], "KUKA iiwa (pybullet_data kuka_iiwa/model.urdf)"
    print("  pybullet_data is not installed (pip install pybullet): the 7-DoF example instead")
    return cad2sim.load(EXAMPLES / "arm_7dof"), "F_8_tcp", "arm_7dof example"


def kernel_rate(mech: cad2sim.Mechanism, frame: str) -> float:
    """Samples/s of FK + Jacobian of ``frame`` on ONE thread, batches of 65536."""
    rng = np.random.default_rng(0)
    Q = rng.uniform(mech.limits[:, 0], mech.limits[:, 1], size=(65536, mech.dof))
    cores, kernel.CORES = kernel.CORES, 1
    try:
        best = np.inf
        for _ in range(5):
            start = time.perf_counter()
            mech.fk(Q, frame=frame)
            mech.jacobian(Q, frame)
            best = min(best, time.perf_counter() - start)
    finally:
        kernel.CORES = cores
    return len(Q) / best


def timed(run) -> tuple[float, cad2sim.Workspace]:
    start = time.perf_counter()
    result = run()
    return time.perf_counter() - start, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=float, default=1e7)
    parser.add_argument("--full", action="store_true", help="also the iiwa at 1e8 samples")
    arguments = parser.parse_args()
    samples = int(arguments.samples)
    with tempfile.TemporaryDirectory() as tmp:
        mech, frame, name = robot(Path(tmp))
        mech.compile()
        print(
            f"cad2sim {cad2sim.__version__}, {name}, {mech.dof} DoF, frame {frame}, "
            f"{kernel.CORES} cores, load {os.getloadavg()[0]:.2f}"
        )
        rate = kernel_rate(mech, frame)
        print(f"  compiled FK + Jacobian, one thread: {rate:,.0f} samples/s")
        settings = dict(samples=samples, voxel=0.01, orientations=200, seed=0)
        seconds, here = timed(lambda: cad2sim.workspace(mech, frame, **settings))
        share = samples / seconds / (kernel.CORES * rate)
        print(
            f"  workspace, this process: {samples:,} samples in {seconds:.1f} s = "
            f"{samples / seconds:,.0f}/s, {share:.0%} of {kernel.CORES} x the kernel's rate "
            f"(target at least 80 %); {here.reached:,} voxels of 10 mm"
        )
        if importlib.util.find_spec("distributed") is None:
            print("  Dask is not installed (pip install 'cad2sim[workspace]'): no cluster row")
        else:
            from distributed import LocalCluster

            with LocalCluster(
                n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
            ) as cluster:
                address = cluster.scheduler_address
                cad2sim.workspace(
                    mech, frame, **{**settings, "samples": 200_000}, scheduler=address
                )
                cluster_seconds, there = timed(
                    lambda: cad2sim.workspace(mech, frame, **settings, scheduler=address)
                )
            same = np.array_equal(here.count, there.count) and np.array_equal(
                here.directions, there.directions
            )
            print(
                f"  workspace, local cluster of 2 worker processes: {cluster_seconds:.1f} s = "
                f"{samples / cluster_seconds:,.0f}/s, {cluster_seconds / seconds - 1:+.0%} over "
                f"this process (aim at most +15 %); maps identical: {same}"
            )
        if arguments.full:
            seconds, big = timed(
                lambda: cad2sim.workspace(mech, frame, **{**settings, "samples": 100_000_000})
            )
            print(
                f"  {name} at 1e8 samples, 10 mm voxels: {seconds:.0f} s "
                f"({1e8 / seconds:,.0f}/s), {big.reached:,} voxels reached, best reachability "
                f"index {np.nanmax(big.reachability):.2f}"
            )


if __name__ == "__main__":
    main()
