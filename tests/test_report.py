"""The LaTeX report compiles for every example and says what the model says; DH parameters
rebuild the FK; `show` draws a picture."""

from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

import cad2sim
from cad2sim.cli import app
from cad2sim.kinematics.dh import dh_table, serial_chain
from cad2sim.report.latex import write_report
from cad2sim.report.tex import escape
from conftest import EXAMPLE_NAMES, EXAMPLES

needs_latex = pytest.mark.skipif(
    shutil.which("pdflatex") is None or shutil.which("pdftotext") is None,
    reason="pdflatex/pdftotext not installed (.ci/run installs them)",
)


def pdf_text(path) -> str:
    text = subprocess.run(
        ["pdftotext", "-layout", str(path), "-"], capture_output=True, text=True, check=True
    ).stdout
    return re.sub(r"(?<=\d) (?=\d)", "", text)  # siunitx groups digits with thin spaces


@needs_latex
@pytest.mark.parametrize("example", EXAMPLE_NAMES)
def test_report_compiles_with_its_tables_and_figures(example, tmp_path):
    mech = cad2sim.load(EXAMPLES / example)
    report = write_report(mech, tmp_path, pdf=True)
    text = pdf_text(report.pdf)
    figures = len(set(re.findall(r"Figure (\d+):", text)))
    tables = len(set(re.findall(r"Table (\d+):", text)))
    assert figures == 5  # the link graph and four renderings
    expected_tables = 6 + bool(mech.model.substructures) + 2 * (serial_chain(mech.model)[1] is None)
    expected_tables += bool(mech.model.couplings)
    assert tables == expected_tables
    if mech.model.couplings:  # the ratios in model units: gear_rack's rack, 20 mm per rad
        assert "0.349066 mm/" in text and "follower" in text
    for link in mech.model.links:
        assert link.name.replace("_", " ") in text.replace("_", " ")
    for key, inertial in mech.model.inertials.items():  # masses as dynamics.yaml gives them
        assert f"{inertial.mass / mech.model.units.to_kg:.6g} kg" in text, key
    for joint in mech.model.joints:
        if joint.limits and joint.limits[0] is not None and joint.type == "revolute":
            low, high = (np.degrees(v) for v in joint.limits[0])
            assert f"{low:.5g}..{high:.5g}".replace("-", "−") in text, joint.label


@needs_latex
def test_cli_doc_writes_a_pdf(tmp_path):
    result = CliRunner().invoke(
        app, ["doc", str(EXAMPLES / "fourbar"), "-o", str(tmp_path), "--pdf"]
    )
    assert result.exit_code == 0, result.output
    assert (tmp_path / "fourbar.pdf").stat().st_size > 10_000
    text = pdf_text(tmp_path / "fourbar.pdf")
    assert "Parallel substructures" in text and "linkage" in text
    assert "No Denavit–Hartenberg parameters: it has closed loops." in text


@needs_latex
def test_pdf_reads_as_written_names_and_zeros(tmp_path):
    report = write_report(cad2sim.load(EXAMPLES / "palletizer"), tmp_path, pdf=True)
    raw = subprocess.run(
        ["pdftotext", "-layout", str(report.pdf), "-"], capture_output=True, text=True, check=True
    ).stdout
    assert "lower_arm" in raw and "upper_arm" in raw  # T1: underscores are characters
    assert "10−" not in raw and "e-1" not in raw  # no round-off dust such as 1 × 10⁻⁹ or 1e-16
    pages = raw.split("\f")
    for number, page in enumerate(pages, 1):  # no heading left alone at the foot of a page
        lines = [line.strip() for line in page.splitlines() if line.strip()]
        if lines and lines[-1].isdigit():
            lines.pop()  # the page number
        heading = lines and re.fullmatch(r"\d+\s+[A-Z][A-Za-z –-]+", lines[-1])
        assert not heading, f"page {number} ends with the heading {lines[-1]!r}"


def test_without_pdflatex_the_tex_is_kept_and_said(tmp_path, monkeypatch):
    import cad2sim.report.latex as latex

    monkeypatch.setattr(latex.shutil, "which", lambda name: None)
    result = CliRunner().invoke(
        app, ["doc", str(EXAMPLES / "scara"), "-o", str(tmp_path / "doc"), "--pdf"]
    )
    assert result.exit_code == 1
    assert "pdflatex is not installed" in result.output
    assert str(tmp_path / "doc" / "scara.tex") in result.output.replace("\n", "")
    assert (tmp_path / "doc" / "scara.tex").is_file()
    assert (tmp_path / "doc" / "scara_pose0.png").is_file()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".cad2sim")]


@needs_latex
def test_a_latex_error_keeps_the_tex_and_its_log(tmp_path, monkeypatch):
    import cad2sim.report.latex as latex

    monkeypatch.setattr(latex, "_render", lambda *_: "\\documentclass{article}\\bad")
    with pytest.raises(latex.LatexError) as error:
        write_report(cad2sim.load(EXAMPLES / "scara"), tmp_path / "doc", pdf=True)
    assert "does not compile" in str(error.value) and "scara.log" in str(error.value)
    assert (tmp_path / "doc" / "scara.tex").is_file() and (tmp_path / "doc" / "scara.log").is_file()


def test_latex_special_characters_are_escaped():
    assert (
        escape("a_b & c% #1 {x} ~ ^ \\")
        == r"a\_b \& c\% \#1 \{x\} \textasciitilde{} \textasciicircum{} \textbackslash{}"
    )


def rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def tr(x, y, z):
    T = np.eye(4)
    T[:3, 3] = x, y, z
    return T


@pytest.mark.filterwarnings("ignore::cad2sim.ground.errors.LimitWarning")  # geometry, any q
@pytest.mark.parametrize("example", ["planar_2r", "scara", "arm_6r", "arm_7dof"])
@pytest.mark.parametrize("convention", ["classic", "modified"])
def test_dh_table_rebuilds_the_fk(example, convention, rng):
    mech = cad2sim.load(EXAMPLES / example)
    table = dh_table(mech.model, convention)
    q = rng.uniform(-1.5, 1.5, (50, mech.dof))
    reference = mech.fk(q, frames=[table.tool_frame])[table.tool_frame]
    for qi, expected in zip(q, reference, strict=True):
        T = table.base
        for row, value in zip(table.rows, qi, strict=True):  # the textbook products, written here
            theta = row.theta + value * (row.kind == "revolute")
            d = row.d + value * (row.kind == "prismatic")
            if convention == "classic":
                T = T @ rz(theta) @ tr(0, 0, d) @ tr(row.a, 0, 0) @ rx(row.alpha)
            else:
                T = T @ rx(row.alpha) @ tr(row.a, 0, 0) @ rz(theta) @ tr(0, 0, d)
        np.testing.assert_allclose(T @ table.tool, expected, atol=1e-8)


def test_dh_table_of_the_6r_is_its_datasheet():
    rows = dh_table(cad2sim.load(EXAMPLES / "arm_6r").model, "classic").rows
    np.testing.assert_allclose([abs(r.a) for r in rows[:3]], [0.025, 0.455, 0.035], atol=1e-9)
    np.testing.assert_allclose(abs(rows[3].d), 0.420, atol=1e-9)
    np.testing.assert_allclose(
        np.degrees([abs(r.alpha) for r in rows[:5]]), [90, 0, 90, 90, 90], atol=1e-7
    )


def test_show_writes_a_picture(tmp_path):
    target = tmp_path / "arm.png"
    result = CliRunner().invoke(
        app, ["show", str(EXAMPLES / "arm_6r"), "--q", "10 -30 40 0 60 0", "-o", str(target)]
    )
    assert result.exit_code == 0, result.output
    image = np.asarray(Image.open(target).convert("L"))
    height, width = image.shape
    assert 500 < height < width < 1200  # about 7.5 x 5.4 in at 120 dpi, cropped to what is drawn
    assert (image < 200).mean() > 0.02  # something is drawn, not a blank canvas
    assert (image[: height // 2, -width // 6 :] < 100).mean() > 0.005  # the legend, at the right
    failed = CliRunner().invoke(
        app,
        ["show", str(EXAMPLES / "platform_3rrr"), "--q", "30 30 30", "-o", str(tmp_path / "x.png")],
    )
    assert failed.exit_code == 1 and "cannot be assembled" in failed.output


@needs_latex
def test_doc_with_a_path_has_the_loads_section(tmp_path):
    """The palletizer's pick-and-place cycle: the table's peaks are the loads' own, the plot is
    in the PDF, and the units come through siunitx."""
    from cad2sim.io.path_csv import read_path
    from cad2sim.loads import actuator_loads

    path = EXAMPLES / "palletizer" / "pick_place.csv"
    result = CliRunner().invoke(
        app,
        [
            "doc",
            str(EXAMPLES / "palletizer"),
            "-o",
            str(tmp_path),
            "--pdf",
            "--path",
            str(path),
            "--payload",
            "100@F_7_tool",
        ],
    )
    assert result.exit_code == 0, result.output
    assert (tmp_path / "palletizer_loads.png").is_file()
    mech = cad2sim.load(EXAMPLES / "palletizer")
    loads = actuator_loads(mech, read_path(path, mech.model), payload=(100.0, "F_7_tool"))
    text = " ".join(pdf_text(tmp_path / "palletizer.pdf").split())
    assert "Loads" in text and "payload 100 kg at F_7_tool" in text
    for peak in loads.peak:
        assert f"{peak:.4g} N m" in text, peak
    assert "Every actuator stays within its effort, velocity and position limits." in text
