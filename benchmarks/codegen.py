"""Generated C kinematics of the 7-DoF arm, timed in C, beside the Python single calls.

Run: ``python benchmarks/codegen.py [--n 1000000]``.  Generates ``arm_7dof``'s C, compiles it
with a small timing harness (``gcc -O2 -DNDEBUG``) and prints nanoseconds per call of the tool
frame's FK, all frames' FK and the tool's Jacobian over ``--n`` random configurations (best of
5), next to one Python call of ``mech.fk`` / ``mech.jacobian`` and of pinocchio's
``forwardKinematics`` + ``updateFramePlacement`` on the equivalent URDF (when installed).
Pinocchio's own C++ is not built here (it needs the Eigen headers, the ``cmeel-eigen`` wheel).
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import cad2sim
from cad2sim.codegen import write_c

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "arm_7dof"
TOOL = "F_8_tcp"

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "arm_7dof_kinematics.h"
static double seconds(void) {
    struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec;
}
int main(int argc, char **argv) {
    long n = argc > 1 ? atol(argv[1]) : 1000000;
    static double Q[1024][ARM_7DOF_DOF], T[ARM_7DOF_NFRAMES][16], J[6 * ARM_7DOF_DOF];
    unsigned long state = 12345;
    for (int i = 0; i < 1024; ++i)
        for (int k = 0; k < ARM_7DOF_DOF; ++k) {
            state = state * 6364136223846793005UL + 1442695040888963407UL;
            Q[i][k] = ((state >> 11) * (1.0 / 9007199254740992.0) - 0.5) * 4.0;
        }
    int tool = ARM_7DOF_NFRAMES - 1;
    double best[3] = {1e30, 1e30, 1e30}, sink = 0.0;
    for (int round = 0; round < 5; ++round) {
        double t0 = seconds();
        for (long i = 0; i < n; ++i) {
            arm_7dof_fk_frame(Q[i & 1023], tool, T[0]);
            sink += T[0][3];
        }
        double t1 = seconds();
        for (long i = 0; i < n / 10; ++i) { arm_7dof_fk(Q[i & 1023], T); sink += T[0][3]; }
        double t2 = seconds();
        for (long i = 0; i < n; ++i) { arm_7dof_jacobian(Q[i & 1023], tool, J); sink += J[0]; }
        double t3 = seconds();
        double d[3] = {(t1 - t0) / n, (t2 - t1) / (n / 10), (t3 - t2) / n};
        for (int k = 0; k < 3; ++k) if (d[k] < best[k]) best[k] = d[k];
    }
    printf("%.1f %.1f %.1f %g\n", best[0] * 1e9, best[1] * 1e9, best[2] * 1e9, sink);
    return 0;
}
"""


def python_call(action, repeat: int = 2000) -> float:
    """Best per-call time (s) of ``action`` over a few batches of calls."""
    best = float("inf")
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(repeat):
            action()
        best = min(best, (time.perf_counter() - start) / repeat)
    return best


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--n", type=int, default=1_000_000)
    n = parser.parse_args().n
    mech = cad2sim.load(EXAMPLE)
    frames = [f for f in mech.frames if f != TOOL] + [TOOL]  # the tool last: index NFRAMES-1
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        write_c(mech, folder / "gen", frames)
        (folder / "bench.c").write_text(HARNESS)
        sources = [str(folder / "bench.c"), str(folder / "gen" / "arm_7dof_kinematics.c")]
        command = ["gcc", "-std=c99", "-O2", "-DNDEBUG", "-I", str(folder / "gen")]
        subprocess.run([*command, "-o", str(folder / "bench"), *sources, "-lm"], check=True)
        run = subprocess.run(
            [str(folder / "bench"), str(n)], capture_output=True, text=True, check=True
        )
    one, every, jacobian = (float(x) for x in run.stdout.split()[:3])
    q = np.zeros(mech.dof) + 0.3
    fk_python = python_call(lambda: mech.fk(q, frames=[TOOL]))
    jacobian_python = python_call(lambda: mech.jacobian(q, TOOL), repeat=500)
    print(f"cad2sim {cad2sim.__version__}, arm_7dof ({mech.dof} DoF, {len(frames)} frames), {n=}")
    print(f"  generated C, tool frame FK          {one:8.1f} ns/call")
    print(f"  generated C, all {len(frames)} frames          {every:8.1f} ns/call")
    print(f"  generated C, tool Jacobian          {jacobian:8.1f} ns/call")
    print(f"  Python mech.fk(q, [tool])           {fk_python * 1e9:8.0f} ns/call")
    print(f"  Python mech.jacobian(q, tool)       {jacobian_python * 1e9:8.0f} ns/call")
    try:
        import pinocchio as pin

        with tempfile.TemporaryDirectory() as tmp:
            urdf = mech.export("urdf", Path(tmp) / "urdf").main["urdf"]
            model = pin.buildModelFromUrdf(str(urdf))
        data = model.createData()
        frame = model.getFrameId(TOOL)
        configuration = pin.neutral(model)

        def pinocchio_call() -> None:
            pin.forwardKinematics(model, data, configuration)
            pin.updateFramePlacement(model, data, frame)

        pinocchio = python_call(pinocchio_call)
        print(f"  pinocchio Python call (FK + frame)  {pinocchio * 1e9:8.0f} ns/call")
        print(f"  pinocchio Python call / generated C tool FK: {pinocchio * 1e9 / one:.1f}x")
    except ImportError:
        print("  pinocchio not installed: pip install pin")


if __name__ == "__main__":
    main()
