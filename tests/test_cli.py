"""The command line: output, exit codes, and no tracebacks."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from cad2sim.cli import app
from conftest import EXAMPLES

runner = CliRunner()


def run(*args: str):
    return runner.invoke(app, list(args))


def test_check_reports_the_model():
    result = run("check", str(EXAMPLES / "scara"))
    assert result.exit_code == 0, result.output
    text = result.output
    assert "scara: 5 links, 4 joints, 4 coordinates; units mm, deg, kg" in text
    assert "coordinates: q_1_2, q_2_3, q_3_4, q_4_5" in text
    assert "frames of interest: F_5_tool, F_1_mount" in text
    # the frame-pair table shows each joint's constant offset D_ij about z
    row = next(line for line in text.splitlines() if line.strip().startswith("2-3"))
    assert "revolute" in row and "-60" in row and "-150..150 deg" in row


def test_fk_table_in_model_units():
    result = run("fk", str(EXAMPLES / "planar_2r"), "--q", "90 0", "--frames", "F_3_tcp")
    assert result.exit_code == 0, result.output
    row = next(line for line in result.output.splitlines() if "F_3_tcp" in line)
    assert row.split()[:5] == ["F_3_tcp", "fore", "0.000000", "550.000000", "80.000000"]
    assert "x [mm]" in result.output


def test_fk_json_si_units_matches_closed_form():
    t1, t2 = 0.4, -1.1
    result = run(
        "fk",
        str(EXAMPLES / "planar_2r"),
        "--q",
        f"{t1},{t2}",
        "--units",
        "si",
        "--frames",
        "F_3_tcp",
        "--json",
    )
    assert result.exit_code == 0, result.output
    document = json.loads(result.output)
    assert document["units"] == {
        "length": "m",
        "q": {"q_1_2": "rad", "q_2_3": "rad"},
        "passive": {},
    }
    T = np.array(document["frames"]["F_3_tcp"])
    expected = [
        0.3 * np.cos(t1) + 0.25 * np.cos(t1 + t2),
        0.3 * np.sin(t1) + 0.25 * np.sin(t1 + t2),
        0.08,
    ]
    np.testing.assert_allclose(T[:3, 3], expected, atol=1e-12)


def test_fk_zero_configuration_by_default():
    result = run("fk", str(EXAMPLES / "screw_jack"), "--json")
    document = json.loads(result.output)
    assert document["q"] == {"q_1_2": 0.0, "q_2_3": 0.0}
    assert document["frames"]["F_3_top"][2][3] == pytest.approx(440.0, abs=1e-9)


def test_invalid_model_exits_2_with_every_problem(example_copy):
    model = example_copy("planar_2r")
    model.replace("frames.csv", "F_3_tcp,", "F_9_tcp,")
    model.replace("mechanism.yaml", "limits: [-160, 160]", "limits: [160, -160]")
    result = run("check", str(model.folder))
    assert result.exit_code == 2
    assert "the model has 2 problems" in result.output
    assert "refers to unknown link 9" in result.output
    assert "Traceback" not in result.output


def test_bad_q_exits_1_with_one_line():
    result = run("fk", str(EXAMPLES / "planar_2r"), "--q", "90")
    assert result.exit_code == 1
    assert result.output.strip() == (
        "error: --q needs 2 finite values for q_1_2 [deg], q_2_3 [deg]; found 1: '90'"
    )


def test_unknown_frame_exits_1():
    result = run("fk", str(EXAMPLES / "planar_2r"), "--frames", "F_3_nope")
    assert result.exit_code == 1
    assert "unknown frame(s) F_3_nope; the model has F_1_2_1" in result.output


def test_installed_command_runs_without_traceback(tmp_path):
    """The real entry point, as a user runs it: help works, a missing model gives one line."""
    help_text = subprocess.run(
        [sys.executable, "-m", "cad2sim", "--help"], capture_output=True, text=True, check=True
    ).stdout
    assert "check" in help_text and "fk" in help_text
    failed = subprocess.run(
        [sys.executable, "-m", "cad2sim", "check", str(tmp_path / "none")],
        capture_output=True,
        text=True,
    )
    assert failed.returncode == 2
    assert "is not a folder" in failed.stderr and "Traceback" not in failed.stderr


def test_check_lists_substructures():
    result = run("check", str(EXAMPLES / "fourbar"))
    assert result.exit_code == 0, result.output
    row = next(line for line in result.output.splitlines() if line.strip().startswith("linkage"))
    assert row.split()[:2] == ["linkage", "auto"]
    assert "3-4" in row and "q_1_2" in row and "q_1_4, q_2_3, q_3_4" in row
    cut = next(line for line in result.output.splitlines() if line.strip().startswith("3-4"))
    assert " cut " in cut
    assert "coordinates: q_1_2" in result.output


def test_fk_of_a_looped_model_prints_the_passive_variables():
    result = run("fk", str(EXAMPLES / "palletizer"), "--q", "0 0 -30 0", "--frames", "F_7_tool")
    assert result.exit_code == 0, result.output
    assert (
        "passive (closed loops): q_3_6 = -30 deg, q_4_5 = 30 deg, q_5_6 = -30 deg" in result.output
    )


def test_unassemblable_configuration_is_one_line():
    result = run("fk", str(EXAMPLES / "platform_3rrr"), "--q", "30 30 30")
    assert result.exit_code == 1
    assert result.output.startswith(
        "error: substructure platform cannot be assembled (auto "
        "solver) at q_1_2 = 30 deg, q_1_3 = 30 deg, q_1_4 = 30 deg"
    )
    assert len(result.output.strip().splitlines()) == 1


def test_examples_lists_and_copies_the_shipped_models(tmp_path):
    listing = run("examples")
    assert listing.exit_code == 0, listing.output
    for name in ("scara", "palletizer", "platform_3rrr"):
        assert name in listing.output
    copied = run("examples", "scara", "-o", str(tmp_path))
    assert copied.exit_code == 0, copied.output
    assert (tmp_path / "scara" / "frames.csv").read_bytes() == (
        EXAMPLES / "scara" / "frames.csv"
    ).read_bytes()
    assert run("check", str(tmp_path / "scara")).exit_code == 0
    again = run("examples", "scara", "-o", str(tmp_path))  # every file there is cad2sim's
    assert again.exit_code == 0, again.output
    (tmp_path / "scara" / "frames.csv").write_text("mine\n")  # the user's edit is kept
    (tmp_path / "scara" / "notes.txt").write_text("mine\n")  # and a file of their own
    refused = run("examples", "scara", "-o", str(tmp_path))
    assert refused.exit_code == 1 and "frames.csv was changed since cad2sim wrote it" in (
        refused.output
    )
    assert (tmp_path / "scara" / "frames.csv").read_text() == "mine\n"
    assert run("examples", "scara", "-o", str(tmp_path), "--force").exit_code == 0
    assert (tmp_path / "scara" / "notes.txt").read_text() == "mine\n"  # never the cad2sim's
    unknown = run("examples", "nope")
    assert unknown.exit_code == 1 and "no example 'nope'; the examples are arm_6r" in unknown.output


def test_examples_all_copies_every_one_so_the_documentation_paths_work(tmp_path):
    result = run("examples", "--all", "-o", str(tmp_path / "examples"))
    assert result.exit_code == 0, result.output
    copied = sorted(p.name for p in (tmp_path / "examples").iterdir() if p.is_dir())
    assert copied == sorted(p.name for p in EXAMPLES.iterdir() if (p / "frames.csv").is_file())
    for name in copied:  # each whole: copying the next one must not remove the last
        for file in (EXAMPLES / name).rglob("*"):
            if file.is_file() and "__pycache__" not in file.parts:
                copy = tmp_path / "examples" / name / file.relative_to(EXAMPLES / name)
                assert copy.read_bytes() == file.read_bytes(), copy
    assert run("check", str(tmp_path / "examples" / "scara")).exit_code == 0
