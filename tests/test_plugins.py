"""Loop solver plugins: the documented protocol works as written, a YAML spec runs no code unless
trusted, and same-named plugin modules of two model folders stay apart."""

from __future__ import annotations

import re
import shutil

import numpy as np
import pytest
from typer.testing import CliRunner

import cad2sim
from cad2sim.cli import app
from cad2sim.kinematics.loops import protocol
from conftest import EXAMPLES


def test_the_protocol_example_is_a_working_plugin():
    """The example in the protocol's docstring, run as it is written there."""
    code = re.search(r"::\n\n(.*?)\n\ncad2sim checks", protocol.__doc__ or "", re.S)[1]
    namespace: dict = {}
    exec(compile(code.replace("\n    ", "\n").strip(), "protocol example", "exec"), namespace)
    Rigid = namespace["Rigid"]
    mech = cad2sim.load(EXAMPLES / "fourbar")
    solver = Rigid(mech.loop("linkage").view)
    assert solver.solve(np.zeros((5, 1))).shape == (5, 3)
    gaps = mech.loop("linkage").view.gaps(np.zeros((1, 1)), np.zeros((1, 3)))
    assert gaps.shape == (1, 1, 2) and gaps.max() < 1e-9  # zero closes the CAD pose


def test_a_plugin_sees_a_read_only_view():
    view = cad2sim.load(EXAMPLES / "fourbar").loop("linkage").view
    with pytest.raises(TypeError):
        view.frames["F_1_2_1"] = np.eye(4)  # type: ignore[index]
    assert view.inputs == ("q_1_2",) and view.passive == ("q_1_4", "q_2_3", "q_3_4")


def plugin_folder(tmp_path, name: str, crank_sign: float):
    """A copy of the four-bar whose solver is ``solvers:Closed`` from its own solvers.py; the
    module answers with ``crank_sign`` so that two folders' modules can be told apart."""
    folder = tmp_path / name
    shutil.copytree(EXAMPLES / "fourbar", folder)
    (folder / "solvers.py").write_text(
        "from cad2sim.kinematics.loops.closed_form import FourBar\n"
        f"SIGN = {crank_sign}\n"
        "class Closed(FourBar):\n    name = 'closed'\n"
    )
    spec = (folder / "mechanism.yaml").read_text()
    (folder / "mechanism.yaml").write_text(spec.replace("solver: auto", "solver: solvers:Closed"))
    return folder


def test_same_named_modules_of_two_folders_are_different_modules(tmp_path):
    import sys

    first = cad2sim.load(plugin_folder(tmp_path, "a", 1.0), trust=True)
    second = cad2sim.load(plugin_folder(tmp_path, "b", -1.0), trust=True)
    a = first.model.substructures[0].solver_class
    b = second.model.substructures[0].solver_class
    assert a is not b
    assert sys.modules[a.__module__].SIGN == 1.0 and sys.modules[b.__module__].SIGN == -1.0
    assert "solvers" not in sys.modules  # nothing imported under the plain file name
    assert not any(str(tmp_path) in p for p in sys.path)


def test_the_cli_refuses_folder_code_without_trust(tmp_path):
    folder = plugin_folder(tmp_path, "c", 1.0)
    refused = CliRunner().invoke(app, ["check", str(folder)])
    assert refused.exit_code == 2
    assert "solvers.py in the model folder" in refused.output and "--trust" in refused.output
    trusted = CliRunner().invoke(app, ["check", str(folder), "--trust"])
    assert trusted.exit_code == 0, trusted.output


def test_a_plugin_that_exits_is_reported_not_obeyed(tmp_path):
    folder = plugin_folder(tmp_path, "d", 1.0)
    (folder / "solvers.py").write_text("import sys\nsys.exit(3)\n")
    with pytest.raises(cad2sim.ModelError, match="cannot import solvers: SystemExit: 3"):
        cad2sim.load(folder, trust=True)
