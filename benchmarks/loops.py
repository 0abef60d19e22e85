"""Closed loops: solve + FK throughput of the auto solver against the closed forms.

Run: ``python benchmarks/loops.py [--n 100000]``.  For the four-bar and the palletizer, the same
model is loaded twice, once with ``solver: auto`` and once with its closed form, and
``mech.fk(Q)`` (which solves the loop, checks its closure and computes every frame) is timed side
by side, best of several interleaved rounds.  The auto solver's one-time tracing of the branch is
timed separately.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

import cad2sim

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
CASES = [("fourbar", "auto", "fourbar"), ("palletizer", "auto", "parallelogram")]


def with_solver(example: str, solver: str, folder: Path) -> cad2sim.Mechanism:
    target = folder / f"{example}_{solver}"
    shutil.copytree(EXAMPLES / example, target)
    spec = target / "mechanism.yaml"
    text = spec.read_text()
    for name in ("auto", "fourbar", "parallelogram"):
        text = text.replace(f"solver: {name}", f"solver: {solver}")
    spec.write_text(text)
    return cad2sim.load(target)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100_000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    print(f"cad2sim {cad2sim.__version__}, N = {args.n}, solve + FK of every frame")
    with tempfile.TemporaryDirectory() as tmp:
        for example, auto_name, exact_name in CASES:
            auto = with_solver(example, auto_name, Path(tmp))
            exact = with_solver(example, exact_name, Path(tmp))
            rng = np.random.default_rng(0)
            lower = np.where(np.isfinite(auto.limits[:, 0]), auto.limits[:, 0], -np.pi)
            upper = np.where(np.isfinite(auto.limits[:, 1]), auto.limits[:, 1], np.pi)
            Q = rng.uniform(lower, upper, size=(args.n, auto.dof))
            start = time.perf_counter()
            auto.fk(Q[:1])  # traces the branch once
            tracing = time.perf_counter() - start
            best = {auto_name: float("inf"), exact_name: float("inf")}
            for _ in range(args.repeat):
                for name, mech in ((auto_name, auto), (exact_name, exact)):
                    start = time.perf_counter()
                    mech.fk(Q)
                    best[name] = min(best[name], time.perf_counter() - start)
            print(f"  {example}:")
            for name, seconds in best.items():
                print(f"    {name:<14} {args.n / seconds:12,.0f} configurations/s")
            print(
                f"    auto / closed form: {best[auto_name] / best[exact_name]:.1f}x the time "
                f"(aim: within 10x); branch tracing once: {tracing:.2f} s"
            )


if __name__ == "__main__":
    main()
