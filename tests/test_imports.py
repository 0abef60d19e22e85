"""The import contract: one table of importers, one route (read once, plan, validate once), the
same result from the Python API and the CLI for every format, one naming rule."""

from __future__ import annotations

import collections
import re
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import cad2sim
from cad2sim.cli import app
from cad2sim.ground import files
from cad2sim.imports import IMPORTERS, Imported, format_of

pytest.importorskip("mujoco")

ROBOT_URDF = """<robot name="two">
  <link name="base"/>
  <link name="arm"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01"
    ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="arm.stl"/></geometry></visual>
    <visual><origin xyz="0 0 0.1"/><geometry><mesh filename="arm.stl"/></geometry></visual>
  </link>
  <joint name="shoulder-pitch" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="5" velocity="2"/></joint>
  <link name="tool"/>
  <joint name="tool joint" type="fixed"><parent link="arm"/><child link="tool"/>
    <origin xyz="0 0 0.3"/></joint>
</robot>
"""


@pytest.fixture
def robot(tmp_path: Path) -> Path:
    import trimesh

    folder = tmp_path / "robot"
    folder.mkdir()
    trimesh.creation.box(extents=(0.05, 0.05, 0.3)).export(folder / "arm.stl")
    (folder / "two.urdf").write_text(ROBOT_URDF)
    return folder / "two.urdf"


def counting_opens(monkeypatch: pytest.MonkeyPatch) -> collections.Counter[Path]:
    """Every file opened through io/files, by resolved path."""
    opened: collections.Counter[Path] = collections.Counter()
    real = files.open_regular

    def counted(path, *args, **kwargs):  # type: ignore[no-untyped-def]
        opened[Path(path).resolve()] += 1
        return real(path, *args, **kwargs)

    monkeypatch.setattr(files, "open_regular", counted)
    return opened


def test_every_format_has_its_command_and_api_function():
    commands = {c.name for c in app.registered_commands}
    assert {"import", *(f"import-{f}" for f in IMPORTERS)} <= commands
    for name in IMPORTERS:
        assert callable(getattr(cad2sim, f"import_{name}")), name
    for importer in IMPORTERS.values():
        for suffix in importer.suffixes:
            assert format_of(Path(f"x{suffix.upper()}")) == importer.format


def test_an_unknown_suffix_names_the_formats_there_are(tmp_path):
    with pytest.raises(cad2sim.InputError, match=r"no importer reads \.obj; it reads .*\.urdf"):
        cad2sim.import_(tmp_path / "robot.obj")
    result = CliRunner().invoke(app, ["import", str(tmp_path / "robot.obj"), "-o", "m"])
    assert result.exit_code == 1 and "no importer reads .obj" in result.output


def test_a_urdf_import_reads_each_file_once_and_validates_once(robot, tmp_path, monkeypatch):
    import cad2sim.validation.assemble as assemble

    opened = counting_opens(monkeypatch)
    validations = []
    real = assemble._assemble

    def counted(*args, **kwargs):  # type: ignore[no-untyped-def]
        validations.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(assemble, "_assemble", counted)
    result = cad2sim.import_(robot, tmp_path / "m")
    sources = {p: n for p, n in opened.items() if p.is_relative_to(robot.parent.resolve())}
    assert sources == {robot.resolve(): 1, (robot.parent / "arm.stl").resolve(): 1}
    assert len(validations) == 1
    assert isinstance(result, Imported) and result.folder == tmp_path / "m"
    # the Model's files are the installed folder's, not the staging folder's
    assert all(p.is_relative_to(tmp_path / "m") for p in result.mechanism.model.sources)
    assert all(p.exists() for p in result.mechanism.model.meshes.values())


def test_a_freecad_import_reads_its_document_once(tmp_path, monkeypatch):
    from conftest import DATA

    opened = counting_opens(monkeypatch)
    source = DATA / "freecad-assembly4" / "Asm4_Example1" / "asm_tuto1.FCStd"
    cad2sim.import_freecad(source, tmp_path / "m")
    assert opened[source.resolve()] == 1, opened


def test_in_memory_and_written_imports_are_the_same_mechanism(robot, tmp_path):
    memory = cad2sim.import_urdf(robot)
    written = cad2sim.import_urdf(robot, tmp_path / "m")
    assert memory.folder is None and memory.notes[0] == written.notes[0]
    a, b = memory.mechanism, written.mechanism
    assert a.coordinates == b.coordinates and a.model.inertials.keys() == b.model.inertials.keys()
    q = np.array([[0.3]])
    for frame, T in b.fk(q).items():
        np.testing.assert_allclose(a.fk(q)[frame], T, rtol=0, atol=1e-12)


def test_one_naming_rule_for_every_format(tmp_path):
    """Names that are not identifiers become identifiers, the source's name in a comment —
    in URDF and MJCF alike (a real MJCF names its joints left-hip-roll)."""
    urdf = tmp_path / "r.urdf"
    urdf.write_text(re.sub(r"<visual>.*?</visual>", "", ROBOT_URDF, flags=re.S))
    mjcf = tmp_path / "r.xml"
    mjcf.write_text(
        "<mujoco><worldbody><body name='left-thigh' pos='0 0 1'>"
        "<joint name='left-hip-roll' axis='1 0 0' range='-1 1' limited='true'/>"
        "<geom type='capsule' fromto='0 0 0 0 0 -0.4' size='0.05'/>"
        "<body name='left shin' pos='0 0 -0.4'><joint name='left-knee' axis='0 1 0'/>"
        "<geom type='sphere' size='0.05'/></body></body></worldbody></mujoco>"
    )
    for path, joint in ((urdf, "shoulder-pitch"), (mjcf, "left-hip-roll")):
        result = cad2sim.import_(path, tmp_path / path.suffix[1:])
        spec = (tmp_path / path.suffix[1:] / "mechanism.yaml").read_text()
        assert f"name: {joint.replace('-', '_')}" in spec and repr(joint) in spec, spec
        assert result.mechanism.dof >= 1


def test_the_cli_route_is_the_api_route(robot, tmp_path):
    result = CliRunner().invoke(app, ["import", str(robot), "-o", str(tmp_path / "a")])
    assert result.exit_code == 0, result.output
    assert "passes cad2sim check" in result.output
    cad2sim.import_(robot, tmp_path / "b")
    for name in ("mechanism.yaml", "frames.csv", "dynamics.yaml", "meshes/arm.stl"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name


def test_what_a_model_folder_cannot_hold_is_listed_not_dropped(tmp_path):
    xml = tmp_path / "welded.xml"
    xml.write_text(
        "<mujoco><worldbody><body name='a'><joint name='j' axis='0 0 1'/>"
        "<geom type='sphere' size='0.1' pos='1 0 0'/></body></worldbody>"
        "<equality><weld body1='a'/></equality></mujoco>"
    )
    result = cad2sim.import_(xml)
    assert "1 equality element(s) not imported" in result.draft.decide["mjcf equality"]
    assert result.mechanism.model.draft  # check repeats it


@pytest.mark.parametrize(
    ("mimics", "said"),
    [({"b": "b"}, "b -> b"), ({"a": "b", "b": "a"}, "a -> b -> a")],
    ids=["self", "round"],
)
def test_mimics_that_go_round_are_the_files_and_said_so(tmp_path, mimics, said):
    """A joint that mimics itself, or mimics that go round: no coupling (none leads), the
    joints left free, and the draft names the file's joints — its own check passes."""
    joints = ""
    for k, name in enumerate(("a", "b")):
        mimic = f"<mimic joint='{mimics[name]}'/>" if name in mimics else ""
        joints += (
            f"<joint name='{name}' type='revolute'><parent link='l{k}'/><child link='l{k + 1}'/>"
            f"<axis xyz='0 0 1'/><limit lower='-1' upper='1' effort='1' velocity='1'/>{mimic}"
            "</joint>"
        )
    links = "".join(f"<link name='l{k}'/>" for k in range(3))
    urdf = tmp_path / "r.urdf"
    urdf.write_text(f"<robot name='r'>{links}{joints}</robot>")
    result = cad2sim.import_urdf(urdf, tmp_path / "m")
    assert not result.mechanism.model.couplings
    assert any(said in what for what in result.draft.decide.values()), result.draft.decide


def test_values_no_robot_has_are_located_problems_and_huge_limits_mean_none(tmp_path):
    """1e308 origins, masses and inertias: one located line each, whatever the format (they
    would be inf and NaN downstream); ±1e308 limits, as files write 'unlimited', are none."""
    urdf = tmp_path / "h.urdf"
    body = (
        "<link name='a'/><link name='b'><inertial><mass value='{mass}'/><inertia ixx='{I}' "
        "iyy='1' izz='1' ixy='0' ixz='0' iyz='0'/></inertial></link><joint name='j' "
        "type='revolute'><parent link='a'/><child link='b'/><origin xyz='{x} 0 0'/>"
        "<axis xyz='{axis} 0 0'/><limit lower='-{limit}' upper='{limit}' effort='1' "
        "velocity='1'/></joint>"
    )
    urdf.write_text(
        "<robot name='h'>"
        + body.format(mass=1e308, I=1.7e308, x=1e308, axis=1, limit=1)
        + "</robot>"
    )
    with pytest.raises(cad2sim.ModelError) as raised:
        cad2sim.import_urdf(urdf)
    said = [str(p) for p in raised.value.problems]
    assert any("link b: mass 1e+308 kg" in p for p in said), said
    assert any("link b: inertia 1.7e+308" in p for p in said), said
    assert any("joint j: placed at 1e+308 m" in p for p in said), said
    urdf.write_text(
        "<robot name='h'>" + body.format(mass=1, I=1, x=0.1, axis=1e308, limit=1e308) + "</robot>"
    )
    result = cad2sim.import_urdf(urdf)  # an axis of 1e308 is x; the limits are none
    assert np.isinf(result.mechanism.limits).all()
    assert "imported as unlimited" in result.draft.decide["joints.1-2"]
