"""``python -m cad2sim`` runs the command line."""

from cad2sim.cli import app

app(prog_name="cad2sim")
