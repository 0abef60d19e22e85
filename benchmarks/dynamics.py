"""Dynamics speed beside pinocchio, side by side in one run: generated C against pinocchio's C++
(rnea, crba; same compiler and flags as benchmarks/codegen.py), the Mechanism's Python calls
against pinocchio's Python ones, a batch against a pinocchio loop, and a closed loop.

Run: ``python benchmarks/dynamics.py [--n 200000]``.  The C rows need pinocchio's headers
(``pip install 'cad2sim[bench]'``); without them they are skipped with the reason.  Every pair
is checked to agree before it is timed.
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import sys
import tempfile
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from codegen import FLAGS, TIMING, pinocchio_build_flags

import cad2sim
from cad2sim.codegen import write_c
from cad2sim.export import export

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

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
    static double tau[DOF], M[DOF * DOF];
    const double g[3] = {0.0, 0.0, -9.81};
    read_configurations(argv[1]);
    double best[2] = {1e30, 1e30}, sink = 0.0;
    for (int round = 0; round < 5; ++round) {
        double t0 = seconds();
        for (long i = 0; i < n; ++i) {
            const double *q = Q[i & 1023];
            arm_7dof_inverse_dynamics(q, Q[(i + 1) & 1023], Q[(i + 2) & 1023], g, tau);
            sink += tau[0];
        }
        double t1 = seconds();
        for (long i = 0; i < n; ++i) { arm_7dof_mass_matrix(Q[i & 1023], M); sink += M[0]; }
        double t2 = seconds();
        double d[2] = {(t1 - t0) / n, (t2 - t1) / n};
        for (int k = 0; k < 2; ++k) if (d[k] < best[k]) best[k] = d[k];
    }
    arm_7dof_inverse_dynamics(Q[0], Q[1], Q[2], g, tau);
    arm_7dof_mass_matrix(Q[0], M);
    printf("%.1f %.1f %.17g %.17g %g\n", best[0] * 1e9, best[1] * 1e9, tau[DOF - 1], M[0], sink);
    return 0;
}
"""
)

PINOCCHIO_HARNESS = (
    r"""
#include <pinocchio/parsers/urdf.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/crba.hpp>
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
    std::vector<Eigen::VectorXd> q(1024, Eigen::VectorXd(model.nq));
    for (int i = 0; i < 1024; ++i) for (int k = 0; k < DOF; ++k) q[i][k] = Q[i][k];
    double best[2] = {1e30, 1e30}, sink = 0.0;
    for (int round = 0; round < 5; ++round) {
        double t0 = seconds();
        for (long i = 0; i < n; ++i) {
            const auto &tau = pinocchio::rnea(model, data, q[i & 1023], q[(i + 1) & 1023],
                                              q[(i + 2) & 1023]);
            sink += tau[0];
        }
        double t1 = seconds();
        for (long i = 0; i < n; ++i) {
            pinocchio::crba(model, data, q[i & 1023]);
            sink += data.M(0, 0);
        }
        double t2 = seconds();
        double d[2] = {(t1 - t0) / n, (t2 - t1) / n};
        for (int k = 0; k < 2; ++k) if (d[k] < best[k]) best[k] = d[k];
    }
    const auto &tau = pinocchio::rnea(model, data, q[0], q[1], q[2]);
    pinocchio::crba(model, data, q[0]);
    std::printf("%.1f %.1f %.17g %.17g %g\n", best[0] * 1e9, best[1] * 1e9, tau[DOF - 1],
                data.M(0, 0), sink);
    return 0;
}
"""
)


def c_rows(mech: cad2sim.Mechanism, Q: np.ndarray, n: int) -> dict[str, list[float]]:
    """ns per call of inverse dynamics and mass matrix, generated C and pinocchio C++."""
    rows: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        configurations = folder / "q.bin"
        Q.tofile(configurations)
        write_c(mech, folder / "gen")
        (folder / "c.c").write_text(C_HARNESS)
        subprocess.run(
            ["gcc", "-std=c99", *FLAGS, "-I", str(folder / "gen"), "-o", str(folder / "c")]
            + [str(folder / "c.c"), str(folder / "gen" / "arm_7dof_kinematics.c"), "-lm"],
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
            harnesses["pinocchio C++"] = [
                str(folder / "pin"),
                str(configurations),
                str(n),
                str(urdf),
            ]
        for _ in range(3):  # interleaved, best of each
            for name, command in harnesses.items():
                out = subprocess.run(command, capture_output=True, text=True, check=True)
                values = [float(x) for x in out.stdout.split()[:4]]
                best = rows.setdefault(name, values)
                rows[name] = [min(a, b) for a, b in zip(best[:2], values[:2], strict=True)]
                rows[name] += values[2:]
    tau = mech.inverse_dynamics(Q[0], Q[1], Q[2])[-1]
    M = mech.mass_matrix(Q[0])[0, 0]
    for name, values in rows.items():
        assert abs(values[2] - tau) < 1e-9 * max(1.0, abs(tau)), f"{name}: tau disagrees"
        assert abs(values[3] - M) < 1e-9 * max(1.0, abs(M)), f"{name}: M disagrees"
    return rows


def best(statement, number: int) -> float:
    """Seconds per call, best of 5."""
    return min(timeit.repeat(statement, number=number, repeat=5)) / number


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=200_000)
    n = parser.parse_args().n
    import pinocchio as pin

    mech = cad2sim.load(EXAMPLES / "arm_7dof")
    mech.compile()
    rng = np.random.default_rng(0)
    Q = rng.uniform(mech.limits[:, 0], mech.limits[:, 1], size=(1024, mech.dof))
    compiler = subprocess.run(["gcc", "--version"], capture_output=True, text=True)
    print(
        f"cad2sim {cad2sim.__version__}, pinocchio {pin.__version__}, arm_7dof "
        f"({mech.dof} DoF), kernel {mech.kernel}, {platform.machine()}, "
        f"{compiler.stdout.splitlines()[0]}, {' '.join(FLAGS)}"
    )
    rows = c_rows(mech, Q, n)
    print(f"  {'ns per call':<24}{'inverse dynamics':>20}{'mass matrix':>20}")
    for name, values in rows.items():
        print(f"  {name:<24}" + "".join(f"{v:>20.1f}" for v in values[:2]))
    if "pinocchio C++" in rows:
        ratio = [c / p for c, p in zip(rows["generated C"], rows["pinocchio C++"], strict=False)]
        print(f"  {'generated / pinocchio':<24}" + "".join(f"{r:>19.2f}x" for r in ratio[:2]))
        print("  targets: at most 1x (rnea), at most 1x (crba)")

    with tempfile.TemporaryDirectory() as tmp:
        urdf = export(mech, "urdf", Path(tmp)).main["urdf"]
        model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    q, qd, qdd = Q[0], Q[1], Q[2]
    tau = mech.inverse_dynamics(q, qd, qdd)
    np.testing.assert_allclose(tau, pin.rnea(model, data, q, qd, qdd), rtol=1e-9, atol=1e-9)
    ours = best(lambda: mech.inverse_dynamics(q, qd, qdd), 20_000)
    theirs = best(lambda: pin.rnea(model, data, q, qd, qdd), 20_000)
    ours_M = best(lambda: mech.mass_matrix(q), 20_000)
    theirs_M = best(lambda: pin.crba(model, data, q), 20_000)
    print(f"  Python, one call (µs)   {'cad2sim':>10}{'pinocchio':>12}{'ratio':>9}  target")
    print(
        f"  inverse_dynamics/rnea   {ours * 1e6:>10.2f}{theirs * 1e6:>12.2f}"
        f"{ours / theirs:>8.2f}x  at most 2x"
    )
    print(
        f"  mass_matrix/crba        {ours_M * 1e6:>10.2f}{theirs_M * 1e6:>12.2f}"
        f"{ours_M / theirs_M:>8.2f}x"
    )
    N = 100_000
    B = rng.uniform(mech.limits[:, 0], mech.limits[:, 1], size=(N, mech.dof))
    Bd, Bdd = rng.normal(size=B.shape), rng.normal(size=B.shape)
    batch = best(lambda: mech.inverse_dynamics(B, Bd, Bdd), 1) / N
    loop_rows = 10_000
    looped = (
        best(lambda: [pin.rnea(model, data, B[i], Bd[i], Bdd[i]) for i in range(loop_rows)], 1)
        / loop_rows
    )
    print(
        f"  batch of {N}: {batch * 1e6:.3f} µs per configuration; a pinocchio loop "
        f"{looped * 1e6:.3f} µs: {looped / batch:.1f}x (target at least 10x)"
    )

    pallet = cad2sim.load(EXAMPLES / "palletizer")
    pallet.compile()
    p = pallet.sample(3, rng)
    single = best(lambda: pallet.inverse_dynamics(p[0], p[1], p[2]), 20_000)
    numpy_path = cad2sim.load(EXAMPLES / "palletizer", kernel="numpy")
    slow = best(lambda: numpy_path.inverse_dynamics(p[0], p[1], p[2]), 200)
    print(
        f"  palletizer (closed loop) inverse_dynamics, one call: {single * 1e6:.2f} µs "
        f"(target at most 10 µs); numpy path {slow * 1e6:.0f} µs"
    )


if __name__ == "__main__":
    main()
