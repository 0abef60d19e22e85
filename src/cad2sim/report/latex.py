"""Write the report (``<name>.tex`` plus its figures) and compile it with pdflatex on request."""

from __future__ import annotations

import datetime
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import jinja2
import numpy as np

from cad2sim.ground.errors import Cad2SimError
from cad2sim.ground.staging import check_output, install, staged
from cad2sim.loads import Loads, loads_figure
from cad2sim.mechanism import Mechanism
from cad2sim.render import configuration_text, picture
from cad2sim.report.content import build_content, loads_content
from cad2sim.report.tex import UNITS, escape, num
from cad2sim.version import __version__

TEMPLATES = Path(__file__).parent / "templates"


class LatexError(Cad2SimError):
    """pdflatex is missing or the document does not compile."""


@dataclass(frozen=True)
class Report:
    tex: Path
    figures: list[Path]
    pdf: Path | None


def write_report(
    mech: Mechanism,
    folder: Path,
    pdf: bool = False,
    seed: int = 0,
    force: bool = False,
    loads: Loads | None = None,
) -> Report:
    """Write the report into ``folder`` (atomically, like an export); compile it when asked.
    With ``loads`` (:func:`cad2sim.loads.actuator_loads` along a path) it has a Loads section:
    the actuators' forces and speeds against their limits, as a table and a plot.

    Raises:
        LatexError: pdflatex is missing or fails; the .tex and its figures (and the LaTeX log)
            are then in ``folder`` all the same, and the message says where.
    """
    folder = Path(folder)
    check_output(folder, mech.model.folder)
    folder.parent.mkdir(parents=True, exist_ok=True)
    with staged(folder.parent, ".cad2sim-doc-") as staging:
        figures = _figures(mech, staging, seed)
        section = None
        if loads is not None:
            plot = f"{mech.name}_loads.png"
            loads_figure(loads, staging / plot)
            section = loads_content(loads, plot)
        tex = staging / f"{mech.name}.tex"
        tex.write_text(_render(mech, figures, section))
        try:
            if pdf:
                compile_pdf(tex)
        except LatexError as error:
            _install(staging, folder, (".tex", ".png", ".log"), force)
            kept = f"{folder / tex.name}" + (
                f", log {folder / tex.with_suffix('.log').name}"
                if (folder / tex.with_suffix(".log").name).is_file()
                else ""
            )
            raise LatexError(f"{error}; kept the report's source: {kept}") from None
        _install(staging, folder, (".tex", ".pdf", ".png"), force)
    return Report(
        folder / tex.name,
        [folder / f["file"] for f in figures] + ([folder / section["figure"]] if section else []),
        folder / f"{mech.name}.pdf" if pdf else None,
    )


def _install(staging: Path, folder: Path, suffixes: tuple[str, ...], force: bool) -> None:
    """Put the report's files in place as one step (pdflatex's other files stay behind)."""
    for path in staging.iterdir():
        if path.suffix not in suffixes:
            path.unlink()
    install(staging, folder, force)


def compile_pdf(tex: Path) -> Path:
    """pdflatex twice (for the table and figure numbers); errors with the log's first error."""
    if shutil.which("pdflatex") is None:
        raise LatexError(
            "pdflatex is not installed (Debian: texlive-latex-base texlive-latex-recommended "
            "texlive-science texlive-pictures lmodern)"
        )
    for _ in range(2):
        run = subprocess.run(
            ["pdflatex", "-interaction=nonstopmode", "-halt-on-error", tex.name],
            cwd=tex.parent,
            capture_output=True,
            text=True,
            timeout=300,
        )
        if run.returncode != 0:
            log = run.stdout
            error = re.search(r"^! (.*)$", log, re.MULTILINE)
            line = re.search(r"^l\.(\d+)", log, re.MULTILINE)
            raise LatexError(
                f"{tex.name} does not compile: {error[1] if error else 'see log'}"
                f"{f' (line {line[1]})' if line else ''}"
            )
    return tex.with_suffix(".pdf")


def _figures(mech: Mechanism, folder: Path, seed: int) -> list[dict]:
    """A rendering at the zero configuration and at three assemblable ones."""
    others = mech.sample(3, np.random.default_rng(seed))
    configurations = [np.zeros(mech.dof), *others]
    out = []
    for n, q in enumerate(configurations):
        name = f"{mech.name}_pose{n}.png"
        picture(mech, [q], folder / name, size=(7.0, 5.6), dpi=150)
        what = "the zero configuration (CAD pose)" if n == 0 else configuration_text(mech, q)
        out.append(
            {
                "file": name,
                "caption": escape(
                    f"The mechanism at {what}: links as their "
                    f"meshes and lines between their frames, "
                    f"frames as x-y-z triads (red, green, blue)."
                ),
            }
        )
    return out


def _render(mech: Mechanism, figures: list[dict], loads: dict | None = None) -> str:
    environment = jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATES),
        block_start_string="<%",
        block_end_string="%>",
        variable_start_string="<<",
        variable_end_string=">>",
        comment_start_string="<#",
        comment_end_string="#>",
        autoescape=False,
        keep_trailing_newline=True,
        undefined=jinja2.StrictUndefined,
    )
    u = mech.model.units
    return environment.get_template("report.tex").render(
        c=build_content(mech),
        loads=loads,
        version=escape(__version__),
        date=datetime.date.today().isoformat(),
        dof=mech.dof,
        figures=figures,
        length=r"\si{" + UNITS[u.length] + "}",
        angle=r"\si{" + UNITS[u.angle] + "}",
        inertia=r"\si{" + UNITS[u.mass] + r"." + UNITS[u.length] + r"\squared}",
        length_unit=UNITS[u.length],
        angle_unit=UNITS[u.angle],
        tol_position=num(mech.model.tolerances.position / u.to_m)[5:-1],
        tol_angle=num(mech.model.tolerances.angle / u.to_rad)[5:-1],
    )
