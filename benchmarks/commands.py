"""Wall time of every command a person runs, on every shipped example, as they feel it.

Each command runs in a fresh process (import time included), three times, best kept; the first
run of a CAD example also fills the tessellation cache, so "warm" is the best of the later runs.
pdflatex's own time is excluded (``doc`` without ``--pdf``).  ``import cad2sim`` is timed the
same way, beside ``import numpy`` as its floor.

    python benchmarks/commands.py [example ...]
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
ROUNDS = 3
TARGET = 3.0  # s, warm cache


def timed(command: list[str]) -> float:
    start = time.perf_counter()
    run = subprocess.run(command, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    if run.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(command)} failed:\n{run.stderr}")
    return elapsed


def best(command: list[str]) -> float:
    return min(timed(command) for _ in range(ROUNDS))


def main() -> None:
    shipped = sorted(p.name for p in EXAMPLES.iterdir() if (p / "frames.csv").is_file())
    names = sys.argv[1:] or shipped
    python = sys.executable
    floor = best([python, "-c", "import numpy"])
    package = best([python, "-c", "import cad2sim"])
    print(f"  import numpy       {floor:6.2f} s")
    print(f"  import cad2sim     {package:6.2f} s   ({package - floor:+.2f} s over numpy)")
    cli = [python, "-m", "cad2sim"]
    slow = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            model = str(EXAMPLES / name)
            commands = {
                "check": [*cli, "check", model],
                "fk": [*cli, "fk", model],
                "export all": [*cli, "export", model, "-o", f"{tmp}/{name}"],
                "verify --n 50": [*cli, "verify", model, "--n", "50"],
                "doc (no pdf)": [*cli, "doc", model, "-o", f"{tmp}/{name}-doc"],
                "show": [*cli, "show", model, "-o", f"{tmp}/{name}.png"],
            }
            timed(commands["check"])  # fills the CAD cache
            row = {label: best(command) for label, command in commands.items()}
            cells = "".join(f"  {k} {v:5.2f} s" for k, v in row.items())
            print(f"  {name:14s}{cells}", flush=True)
            slow += [f"{name} {k}" for k, v in row.items() if v > TARGET]
    print(f"over {TARGET:g} s: {', '.join(slow) or 'none'}")


if __name__ == "__main__":
    main()
