"""The ``cad2sim`` command: thin — it parses, calls the API, prints, and maps errors to exit codes.

Each command lives in the module of its concern and registers itself on ``app``.
"""

from cad2sim.cli import examples, imports, inspection, loads, outputs, workspace  # noqa: F401 - registers the commands
from cad2sim.cli.app import app

__all__ = ["app"]
