"""import-urdf on every robot of example-robot-data: the time with meshes and without, the check,
and the worst link-pose error against pinocchio before and after the round trip through
cad2sim's URDF export; prints the README's table (python benchmarks/urdf_import.py [NAME ...])."""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from cad2sim.ground.errors import Cad2SimError
from cad2sim.imports import import_urdf
from robot_collection import NO_MECHANISM, collection, round_trip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("names", nargs="*", help="URDF file names (default: all)")
    options = parser.parse_args()
    robots = [p for p in collection() if not options.names or p.name in options.names]
    rows = []
    for k, urdf in enumerate(robots, start=1):
        with tempfile.TemporaryDirectory() as work:
            folder = Path(work) / "model"
            try:
                start = time.perf_counter()
                notes = import_urdf(urdf, folder).notes
                with_meshes = time.perf_counter() - start
                start = time.perf_counter()
                import_urdf(urdf, Path(work) / "bare", meshes=False)
                bare = time.perf_counter() - start
            except Cad2SimError as error:
                why = NO_MECHANISM.get(urdf.name, str(error)[:80]).replace(".s.", "(s)")
                rows.append((urdf.name, "-", "-", "-", "-", "-", f"not imported: {why}"))
                print(f"[{k}/{len(robots)}] {urdf.name}: not imported", file=sys.stderr)
                continue
            direct, exported = round_trip(urdf, folder)
            missing = sum("not imported" in n and n.startswith("mesh") for n in notes)
            meshes = (
                len(list((folder / "meshes").glob("*.stl"))) if (folder / "meshes").is_dir() else 0
            )
            result = "pass" if max(direct, exported) < 1e-10 else "FAIL"
            rows.append(
                (
                    urdf.name,
                    f"{with_meshes:.2f}",
                    f"{bare:.2f}",
                    f"{meshes}" + (f" ({missing} unread)" if missing else ""),
                    f"{direct:.1e}",
                    f"{exported:.1e}",
                    result,
                )
            )
            print(f"[{k}/{len(robots)}] {urdf.name}: {result}", file=sys.stderr)
    print(
        "| robot | import s | without meshes s | meshes | error vs pinocchio | after export "
        "| result |"
    )
    print("|---|---|---|---|---|---|---|")
    for row in rows:
        print("| " + " | ".join(row) + " |")
    passed = sum(row[-1] == "pass" for row in rows)
    print(f"\n{passed} of {len(rows)} robots pass (link poses to 1e-10 at 200 configurations)")


if __name__ == "__main__":
    main()
