"""The example models cad2sim ships: where they are, what each one is, and copying one out.

An installed wheel holds the small examples inside the package (``cad2sim/examples``, copied
there when the wheel is built, see ``setup.py``); a checkout or the sdist has them all in the
repository's ``examples/`` — among them ``v4_engine``, whose FreeCAD documents are too large for
the wheel.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

from cad2sim.ground.errors import Cad2SimError
from cad2sim.ground.staging import install, staged
from cad2sim.ground.text import inert

REPOSITORY_ONLY = {"v4_engine": "its FreeCAD documents (480 KB) are in the sdist and repository"}


@dataclass(frozen=True)
class Example:
    name: str
    folder: Path
    summary: str  # the first comment line of its spec


def folders() -> list[Path]:
    """Where examples are: the package's own copy (a wheel), the checkout's ``examples/``."""
    package = Path(__file__).resolve().parent
    return [p for p in (package / "examples", package.parents[1] / "examples") if p.is_dir()]


def examples() -> list[Example]:
    """Every shipped example that is here, by name (the package's copy first)."""
    found: dict[str, Example] = {}
    for root in folders():
        for folder in sorted(root.iterdir()):
            if folder.name in found or not (folder / "frames.csv").is_file():
                continue
            found[folder.name] = Example(folder.name, folder, _summary(folder))
    return sorted(found.values(), key=lambda e: e.name)


def copy_example(name: str, output: Path, force: bool = False) -> Path:
    """Copy example ``name`` into ``output/<name>`` (whole or not at all); returns the folder.

    Raises:
        Cad2SimError: no such example (or one only the repository has), or files in the way.
    """
    known = {e.name: e for e in examples()}
    if name not in known:
        if name in REPOSITORY_ONLY:
            raise Cad2SimError(
                f"example {name} is not in the installed package: {REPOSITORY_ONLY[name]}"
            )
        raise Cad2SimError(
            f"no example {inert(name)!r}; the examples are {', '.join(known) or 'none'}"
        )
    target = Path(output) / name
    with staged(Path(output), ".cad2sim-example-") as staging:
        shutil.copytree(
            known[name].folder,
            staging / name,
            ignore=shutil.ignore_patterns("__pycache__", "*.pyc", ".cad2sim-*"),
        )
        # its own folder, its own manifest: a copy made before is replaced, a user's file is not
        install(staging / name, target, force)
    return target


def _summary(folder: Path) -> str:
    for spec in ("mechanism.yaml", "mechanism.py"):
        path = folder / spec
        if path.is_file():
            for line in path.read_text(errors="replace").splitlines():
                text = line.strip().lstrip("#").strip().strip('"').strip()
                if text:
                    return text
    return ""
