"""The CLI as a click command, for the documentation site's generated CLI reference
(mkdocs-click reads ``cad2sim.cli.reference:command``)."""

import typer

from cad2sim.cli import app

command = typer.main.get_command(app)
