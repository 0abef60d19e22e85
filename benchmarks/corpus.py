"""Real CAD nobody here made: every assembly of tests/data/corpus drafted, checked and verified
through the CLI, its joints compared with the expected.yaml read from its documents, and the
table printed that the README shows (python benchmarks/corpus.py [--n 20] [NAME ...])."""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from corpus import assemblies, run, table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("names", nargs="*", help="assemblies to run (default: all)")
    parser.add_argument("--n", type=int, default=20, help="configurations verify compares")
    options = parser.parse_args()
    chosen = [a for a in assemblies() if not options.names or a.name in options.names]
    outcomes = []
    for k, folder in enumerate(chosen, start=1):
        start = time.perf_counter()
        with tempfile.TemporaryDirectory() as work:
            outcome = run(folder, Path(work), n=options.n)
        outcomes.append(outcome)
        state = "usable" if outcome.usable else "not usable"
        print(f"[{k}/{len(chosen)}] {folder.name}: {state} ({time.perf_counter() - start:.0f} s)")
        for message in outcome.messages:
            print("   ", message.replace("\n", "\n    "))
    print()
    print(table(outcomes))


if __name__ == "__main__":
    main()
