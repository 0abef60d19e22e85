"""Generated C kinematics of the 7-DoF arm beside pinocchio's C++, same compiler and flags.

Run: ``python benchmarks/codegen.py [--n 1000000]``.  Generates ``arm_7dof``'s C and compiles
two timing harnesses with ``-O2 -DNDEBUG -fno-math-errno`` (without NDEBUG pinocchio's checks
more than double its time; without -fno-math-errno neither may merge a sin and a cos into one
call): one calling the generated ``arm_7dof_fk_frame`` / ``_fk`` / ``_jacobian``, one calling
pinocchio's ``forwardKinematics`` + ``updateFramePlacement`` / ``updateFramePlacements`` /
``computeFrameJacobian`` on the URDF cadsim exports of the same model.  Both read the same 1024
random configurations and loop over them ``--n`` times (best of 5 loops, of 3 interleaved runs);
both print the tool pose of the first one, which must agree.

Pinocchio's C++ needs its headers and libraries (the ``pin`` wheel), Eigen (``cmeel-eigen``) and
the urdfdom headers (``cmeel-urdfdom-headers``): ``pip install 'cad2sim[bench]'``.  Without them
the pinocchio row is skipped with the reason.
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

import numpy as np

import cad2sim
from cad2sim.codegen import write_c
from cad2sim.export import export

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "arm_7dof"
TOOL = "F_8_tcp"
FLAGS = ["-O2", "-DNDEBUG", "-fno-math-errno"]  # errno after sin(): read by neither

TIMING = r"""
static double seconds(void) {
    struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec;
}
static double Q[1024][DOF];
static void read_configurations(const char *path) {
    FILE *f = fopen(path, "rb");
    if (!f || fread(Q, sizeof Q, 1, f) != 1) { perror(path); exit(2); }
    fclose(f);
}
"""

C_HARNESS = (
    r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "arm_7dof_kinematics.h"
#define DOF ARM_7DOF_DOF
"""
    + TIMING
    + r"""
int main(int argc, char **argv) {
    long n = atol(argv[2]);
    static double T[ARM_7DOF_NFRAMES][16], J[6 * DOF];
    read_configurations(argv[1]);
    int tool = ARM_7DOF_NFRAMES - 1;
    double best[3] = {1e30, 1e30, 1e30}, sink = 0.0;
    for (int round = 0; round < 5; ++round) {
        double t0 = seconds();
        for (long i = 0; i < n; ++i) {
            arm_7dof_fk_frame(Q[i & 1023], tool, T[0]); sink += T[0][3];
        }
        double t1 = seconds();
        for (long i = 0; i < n; ++i) { arm_7dof_fk(Q[i & 1023], T); sink += T[0][3]; }
        double t2 = seconds();
        for (long i = 0; i < n; ++i) { arm_7dof_jacobian(Q[i & 1023], tool, J); sink += J[0]; }
        double t3 = seconds();
        double d[3] = {(t1 - t0) / n, (t2 - t1) / n, (t3 - t2) / n};
        for (int k = 0; k < 3; ++k) if (d[k] < best[k]) best[k] = d[k];
    }
    arm_7dof_fk_frame(Q[0], tool, T[0]);
    printf("%.1f %.1f %.1f %.17g %.17g %.17g %g\n", best[0] * 1e9, best[1] * 1e9, best[2] * 1e9,
           T[0][3], T[0][7], T[0][11], sink);
    return 0;
}
"""
)

PINOCCHIO_HARNESS = (
    r"""
#include <pinocchio/parsers/urdf.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#define DOF 7
"""
    + TIMING
    + r"""
int main(int argc, char **argv) {
    long n = std::atol(argv[2]);
    read_configurations(argv[1]);
    pinocchio::Model model;
    pinocchio::urdf::buildModel(argv[3], model);
    pinocchio::Data data(model);
    const auto tool = model.getFrameId(argv[4]);
    std::vector<Eigen::VectorXd> q(1024, Eigen::VectorXd(model.nq));
    for (int i = 0; i < 1024; ++i) for (int k = 0; k < DOF; ++k) q[i][k] = Q[i][k];
    pinocchio::Data::Matrix6x J(6, model.nv);
    double best[3] = {1e30, 1e30, 1e30}, sink = 0.0;
    for (int round = 0; round < 5; ++round) {
        double t0 = seconds();
        for (long i = 0; i < n; ++i) {
            pinocchio::forwardKinematics(model, data, q[i & 1023]);
            pinocchio::updateFramePlacement(model, data, tool);
            sink += data.oMf[tool].translation()[0];
        }
        double t1 = seconds();
        for (long i = 0; i < n; ++i) {
            pinocchio::forwardKinematics(model, data, q[i & 1023]);
            pinocchio::updateFramePlacements(model, data);
            sink += data.oMf[tool].translation()[0];
        }
        double t2 = seconds();
        for (long i = 0; i < n; ++i) {
            J.setZero();
            pinocchio::computeFrameJacobian(model, data, q[i & 1023], tool,
                                            pinocchio::LOCAL_WORLD_ALIGNED, J);
            sink += J(0, 0);
        }
        double t3 = seconds();
        double d[3] = {(t1 - t0) / n, (t2 - t1) / n, (t3 - t2) / n};
        for (int k = 0; k < 3; ++k) if (d[k] < best[k]) best[k] = d[k];
    }
    pinocchio::forwardKinematics(model, data, q[0]);
    pinocchio::updateFramePlacement(model, data, tool);
    const auto p = data.oMf[tool].translation();
    std::printf("%.1f %.1f %.1f %.17g %.17g %.17g %g\n", best[0] * 1e9, best[1] * 1e9,
                best[2] * 1e9, p[0], p[1], p[2], sink);
    return 0;
}
"""
)


def pinocchio_build_flags() -> list[str] | str:
    """Compiler flags for pinocchio's C++ from the installed wheels, or why there are none."""
    prefix = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"
    include = prefix / "include"
    missing = [
        wheel
        for wheel, header in (
            ("pin", include / "pinocchio" / "parsers" / "urdf.hpp"),
            ("cmeel-eigen", include / "eigen3" / "Eigen" / "Core"),
            ("cmeel-urdfdom-headers", include / "urdfdom_headers" / "urdf_model" / "model.h"),
        )
        if not header.is_file()
    ]
    if missing:
        return f"pip install {' '.join(missing)} (or 'cad2sim[bench]')"
    # the definitions pinocchio's CMake package gives its users
    definitions = [
        "BOOST_MPL_LIMIT_LIST_SIZE=30",
        "BOOST_MPL_LIMIT_VECTOR_SIZE=30",
        "BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
        "PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION",
        "PINOCCHIO_WITH_URDFDOM",
    ]
    return [
        "-std=c++17",
        *(f"-D{d}" for d in definitions),
        *(f"-I{include / sub}" for sub in ("", "eigen3", "urdfdom_headers")),
        f"-L{prefix / 'lib'}",
        f"-Wl,-rpath,{prefix / 'lib'}",
    ]


def run(command: list[str]) -> list[float]:
    """ns per configuration of tool FK, all-frames FK and tool Jacobian, then the tool's origin."""
    out = subprocess.run(command, capture_output=True, text=True, check=True)
    return [float(x) for x in out.stdout.split()[:6]]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1_000_000)
    n = parser.parse_args().n
    mech = cad2sim.load(EXAMPLE, kernel="numpy")
    frames = [f for f in mech.frames if f != TOOL] + [TOOL]  # the tool last: index NFRAMES-1
    rng = np.random.default_rng(0)
    Q = rng.uniform(mech.limits[:, 0], mech.limits[:, 1], size=(1024, mech.dof))
    reference = mech.fk(Q[0], frames=[TOOL])[TOOL][:3, 3]
    compiler = subprocess.run(["g++", "--version"], capture_output=True, text=True)
    print(
        f"cad2sim {cad2sim.__version__}, arm_7dof ({mech.dof} DoF, {len(frames)} frames), "
        f"n = {n}, {platform.machine()}, {compiler.stdout.splitlines()[0]}, {' '.join(FLAGS)}"
    )
    rows: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        configurations = folder / "q.bin"
        Q.tofile(configurations)
        write_c(mech, folder / "gen", frames)
        (folder / "c.c").write_text(C_HARNESS)
        sources = [str(folder / "c.c"), str(folder / "gen" / "arm_7dof_kinematics.c")]
        subprocess.run(
            ["gcc", "-std=c99", *FLAGS, "-I", str(folder / "gen"), "-o", str(folder / "c")]
            + [*sources, "-lm"],
            check=True,
        )
        harnesses = {"generated C": [str(folder / "c"), str(configurations), str(n)]}
        flags = pinocchio_build_flags()
        if isinstance(flags, str):
            print(f"  pinocchio C++ skipped: {flags}")
        else:
            urdf = export(mech, "urdf", folder / "urdf").main["urdf"]
            (folder / "pin.cpp").write_text(PINOCCHIO_HARNESS)
            print("  compiling the pinocchio harness (about 30 s) ...", file=sys.stderr)
            subprocess.run(
                ["g++", *FLAGS, str(folder / "pin.cpp"), "-o", str(folder / "pin"), *flags]
                + ["-lpinocchio_default", "-lpinocchio_parsers"],
                check=True,
            )
            harnesses["pinocchio C++"] = [str(folder / "pin"), str(configurations), str(n)]
            harnesses["pinocchio C++"] += [str(urdf), TOOL]
        for _ in range(3):  # interleaved, best of each: machine noise hits both alike
            for name, command in harnesses.items():
                values = run(command)
                best = rows.setdefault(name, values)
                rows[name] = [
                    min(a, b) for a, b in zip(best[:3], values[:3], strict=True)
                ] + values[3:]
    labels = ["tool frame FK", f"all {len(frames)} frames FK", "tool Jacobian"]
    print(f"  {'ns per configuration':<22}" + "".join(f"{label:>20}" for label in labels))
    for name, values in rows.items():
        print(f"  {name:<22}" + "".join(f"{v:>20.1f}" for v in values[:3]))
        error = np.abs(np.array(values[3:6]) - reference).max()
        assert error < 1e-9, f"{name} disagrees with cad2sim's FK by {error:.2e} m"
    if "pinocchio C++" in rows:
        ratio = [c / p for c, p in zip(rows["generated C"], rows["pinocchio C++"], strict=False)]
        print(f"  {'generated / pinocchio':<22}" + "".join(f"{r:>19.2f}x" for r in ratio[:3]))
        print(
            "  targets: tool frame FK and tool Jacobian at most 0.5x, all frames at most 0.7x; "
            "both agree with cad2sim's numpy FK"
        )


if __name__ == "__main__":
    main()
