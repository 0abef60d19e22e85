"""The wheel carries the small example models inside the package (``cad2sim/examples``), so that
``cad2sim examples NAME`` works without a checkout; everything else is in pyproject.toml."""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

REPOSITORY_ONLY = {"v4_engine"}  # its FreeCAD documents: in the sdist and the repository only


class BuildWithExamples(build_py):
    def run(self) -> None:
        super().run()
        source = Path(__file__).resolve().parent / "examples"
        target = Path(self.build_lib) / "cad2sim" / "examples"
        for folder in sorted(source.iterdir()):
            if folder.name in REPOSITORY_ONLY or not (folder / "frames.csv").is_file():
                continue
            shutil.copytree(
                folder,
                target / folder.name,
                ignore=shutil.ignore_patterns("__pycache__", "*.pyc", ".cad2sim-*"),
                dirs_exist_ok=True,
            )


setup(cmdclass={"build_py": BuildWithExamples})
