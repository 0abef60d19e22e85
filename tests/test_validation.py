"""Every validation rule, each with a deliberately broken model and the message it must give."""

from __future__ import annotations

import pytest

import cad2sim

SPEC = "mechanism.yaml"
FRAMES = "frames.csv"
DYNAMICS = "dynamics.yaml"
ROW_121 = "F_1_2_1,0.000000,0.000000,80.000000,1.000000,0.000000,0.000000,0.000000"


def problems_of(folder) -> list[str]:
    with pytest.raises(cad2sim.ModelError) as caught:
        cad2sim.load(folder)
    return [str(p) for p in caught.value.problems]


def assert_reported(folder, *expected: str) -> None:
    found = problems_of(folder)
    for text in expected:
        assert any(text in p for p in found), f"{text!r} not in {found}"


# (file, text to replace, replacement, expected message fragments)
BROKEN_PLANAR_2R = {
    "frame name following no rule": (
        FRAMES,
        "F_1_2_1,",
        "F_tool,",
        [
            "frames.csv: line 2 (F_tool): frame name follows no rule",
            "joint 1-2: missing frame F_1_2_1",
        ],
    ),
    "joint frame on a link not of the joint": (
        FRAMES,
        "F_1_2_1,",
        "F_1_2_3,",
        ["must be 1 or 2, found 3"],
    ),
    "joint frame with i > j": (FRAMES, "F_1_2_1,", "F_2_1_1,", ["written with i < j: F_1_2_1"]),
    "extra joint frame": (
        FRAMES,
        "F_1_2_1,",
        ROW_121.replace("F_1_2_1", "F_1_3_1") + "\nF_1_2_1,",
        ["line 2 (F_1_3_1): extra frame: the spec has no joint 1-3"],
    ),
    "frame of interest on an unknown link": (
        FRAMES,
        "F_3_tcp,",
        "F_9_tcp,",
        ["(F_9_tcp): refers to unknown link 9"],
    ),
    "duplicate frame": (
        FRAMES,
        "F_1_2_1,",
        ROW_121 + "\nF_1_2_1,",
        ["frame F_1_2_1 is listed twice (first on line 2)"],
    ),
    "origins apart": (
        FRAMES,
        "F_1_2_1,0.000000,0.000000,80.000000",
        "F_1_2_1,0.840000,0.000000,80.000000",
        [
            "frames.csv: joint 1-2: origins of F_1_2_1 and F_1_2_2 are 0.84 mm apart "
            "(tolerance 0.01 mm)"
        ],
    ),
    "z axes opposite": (
        FRAMES,
        ROW_121,
        ROW_121.replace(
            "1.000000,0.000000,0.000000,0.000000", "0.000000,1.000000,0.000000,0.000000"
        ),
        ["z axes of F_1_2_1 and F_1_2_2 differ by 180 deg"],
    ),
    "not a number": (FRAMES, "F_1_2_1,0.000000", "F_1_2_1,abc", ["x='abc' is not a number"]),
    "NaN": (FRAMES, "F_1_2_1,0.000000", "F_1_2_1,nan", ["x='nan' is not finite"]),
    "infinite": (FRAMES, "F_1_2_1,0.000000", "F_1_2_1,inf", ["x='inf' is not finite"]),
    "short row": (FRAMES, ROW_121, "F_1_2_1,0,0,80", ["line 2: expected 8 columns, found 4"]),
    "not a unit quaternion": (
        FRAMES,
        ROW_121,
        ROW_121.replace("1.000000,0.000000,0.000000,0.000000", "2,0,0,0"),
        ["quaternion has norm 2"],
    ),
    "bad header": (FRAMES, "frame,x,y,z,qw", "name,x,y,z,qw", ["line 1: header must be"]),
    "unknown joint type": (
        SPEC,
        "1-2: {type: revolute",
        "1-2: {type: hinge",
        ["joint 1-2: type must be one of fixed, revolute"],
    ),
    "limits reversed": (
        SPEC,
        "limits: [-160, 160]",
        "limits: [160, -160]",
        ["joint 1-2: limits: lower 160 deg is above upper -160 deg"],
    ),
    "limit not a number": (
        SPEC,
        "limits: [-160, 160]",
        "limits: [-160, .nan]",
        ["limits[1] must be finite, found nan"],
    ),
    "bad units": (
        SPEC,
        "length: mm",
        "length: furlong",
        ["units.length: expected one of m|cm|mm|in, found 'furlong'"],
    ),
    "unknown spec field": (
        SPEC,
        "name: planar_2r",
        "name: planar_2r\ncolour: red",
        ["unknown field 'colour'"],
    ),
    "bad model name": (SPEC, "name: planar_2r", "name: planar 2r", ["name: expected letters"]),
    "joint on unknown link": (
        SPEC,
        "2-3: {type",
        "2-4: {type",
        ["joint 2-4: refers to unknown link(s) [4]"],
    ),
    "joint written i > j": (SPEC, "2-3: {type", "3-2: {type", ["write joints with i < j"]),
    "links with a gap": (SPEC, "3: fore", "4: fore", ["numbered 1..3 without gaps"]),
    "duplicate YAML key": (
        SPEC,
        "  2: upper",
        "  2: upper\n  2: fore",
        ["mechanism.yaml: line 7, column 3: malformed YAML: key 2 given twice"],
    ),
    "malformed YAML": (SPEC, "links:", "links: [", ["mechanism.yaml: line"]),
    "python tag in YAML": (
        SPEC,
        "name: planar_2r",
        "name: !!python/object/apply:os.system [ls]",
        ["tags that build Python objects are not allowed"],
    ),
    "missing screw lead": (
        SPEC,
        "1-2: {type: revolute",
        "1-2: {type: screw",
        ["a screw joint needs 'lead'"],
    ),
    "negative mass": (DYNAMICS, "mass: 4.8384", "mass: -1", ["link base: mass must be positive"]),
    "dynamics for an unknown link": (DYNAMICS, "base:", "plinth:", ["link plinth: is not a link"]),
}


@pytest.mark.parametrize("case", sorted(BROKEN_PLANAR_2R))
def test_broken_model_is_reported(case, example_copy):
    file, old, new, expected = BROKEN_PLANAR_2R[case]
    model = example_copy("planar_2r")
    model.replace(file, old, new)
    assert_reported(model.folder, *expected)


@pytest.mark.parametrize(
    ("inertia", "message"),
    [
        ("[1, 1, 5, 0, 0, 0]", "principal moments 1, 1, 5 kg*mm^2 violate the triangle inequality"),
        (
            "[-1, 2, 2, 0, 0, 0]",
            "inertia must be positive definite; principal moments are -1, 2, 2",
        ),
        ("[1, 1, 1, 2, 0, 0]", "inertia must be positive definite"),
    ],
)
def test_inertia_must_be_physical(inertia, message, example_copy):
    model = example_copy("planar_2r")
    text = model.text(DYNAMICS)
    start = text.index("inertia: [")
    end = text.index("]", start) + 1
    model.write(DYNAMICS, text[:start] + f"inertia: {inertia}" + text[end:])
    assert_reported(model.folder, f"dynamics.yaml: link base: {message}")


def test_all_problems_are_reported_together(example_copy):
    model = example_copy("planar_2r")
    model.replace(SPEC, "limits: [-160, 160]", "limits: [160, -160]")
    model.replace(FRAMES, "F_3_tcp,", "F_9_tcp,")
    model.replace(DYNAMICS, "mass: 4.8384", "mass: -1")
    found = problems_of(model.folder)
    assert len(found) == 3, found


def test_rotation_matrix_checks(example_copy):
    model = example_copy("scara")
    # CAD rounding (6 decimals) is accepted as is; a sheared matrix is not
    row = model.text(FRAMES).splitlines()[1]
    assert row.startswith("F_1_2_1,")
    model.replace(FRAMES, row, "F_1_2_1,0,0,400,1,0.2,0,0,1,0,0,0,1")
    assert_reported(model.folder, "r11..r33 is not a rotation matrix")


def test_reflection_is_rejected(example_copy):
    model = example_copy("scara")
    row = model.text(FRAMES).splitlines()[1]
    model.replace(FRAMES, row, "F_1_2_1,0,0,400,1,0,0,0,1,0,0,0,-1")
    assert_reported(model.folder, "det = -1 (expected 1)")


def test_tree_with_unknown_joint_and_missing_link(example_copy):
    model = example_copy("scara")
    model.replace(SPEC, "tree: [1-2, 2-3, 3-4, 4-5]", "tree: [1-2, 2-3, 3-4, 4-6]")
    assert_reported(model.folder, "tree: joint 4-6 is not in joints", "does not reach link(s) [5]")


def test_tree_with_a_cycle(tmp_path):
    spec = {
        "name": "loop",
        "links": {1: "a", 2: "b", 3: "c"},
        "joints": {
            "1-2": {"type": "revolute"},
            "2-3": {"type": "revolute"},
            "1-3": {"type": "revolute"},
        },
        "tree": ["1-2", "2-3", "1-3"],
    }
    with pytest.raises(cad2sim.ModelError, match="has a cycle"):
        cad2sim.build(spec, _frames_for(spec))


def test_link_graph_with_loops_but_no_tree():
    spec = {
        "name": "loop",
        "links": {1: "a", 2: "b", 3: "c"},
        "joints": {
            "1-2": {"type": "revolute"},
            "2-3": {"type": "revolute"},
            "1-3": {"type": "revolute"},
        },
    }
    with pytest.raises(cad2sim.ModelError, match=r"closed loops; give a spanning tree"):
        cad2sim.build(spec, _frames_for(spec))


def test_tree_not_t_compatible():
    spec = {
        "name": "chain",
        "links": {1: "a", 2: "b", 3: "c"},
        "joints": {"1-3": {"type": "revolute"}, "2-3": {"type": "revolute"}},
    }
    with pytest.raises(
        cad2sim.ModelError,
        match=r"not T-compatible: link 2's parent in the link "
        r"graph is link 3",
    ):
        cad2sim.build(spec, _frames_for(spec))


def test_missing_files(tmp_path, example_copy):
    assert_reported(tmp_path / "nowhere", "is not a folder")
    (tmp_path / "empty").mkdir()
    assert_reported(tmp_path / "empty", "has no spec", "has no frames.csv")
    model = example_copy("planar_2r")
    (model.folder / FRAMES).unlink()
    assert_reported(model.folder, "has no frames.csv")


def test_both_spec_files_is_an_error(example_copy):
    model = example_copy("planar_2r")
    model.write("mechanism.py", "")
    assert_reported(model.folder, "has both mechanism.yaml and mechanism.py")


def test_unreadable_file(example_copy):
    model = example_copy("planar_2r")
    (model.folder / FRAMES).write_bytes(b"\xff\xfe\x00broken")
    assert_reported(model.folder, "frames.csv: cannot be read")


def test_python_spec_errors(example_copy):
    model = example_copy("camera_rig")
    model.replace("mechanism.py", '"type": "planar"', '"type": "rolling"')
    assert_reported(model.folder, "mechanism.py: joint 1-2: type must be one of")
    model.write("mechanism.py", "import cad2sim\nraise RuntimeError('boom')\n")
    assert_reported(model.folder, "mechanism.py: line 2: raised RuntimeError: boom")
    model.write("mechanism.py", "x = 1\n")
    assert_reported(model.folder, "expected exactly one subclass of cad2sim.MechanismSpec")


def test_stray_mesh(example_copy):
    model = example_copy("planar_2r")
    (model.folder / "meshes" / "wheel.stl").write_bytes(
        (model.folder / "meshes" / "base.stl").read_bytes()
    )
    assert_reported(model.folder, "meshes/wheel.stl: belongs to no link")


def test_tolerances_are_configurable(example_copy):
    model = example_copy("planar_2r")
    model.replace(
        FRAMES, "F_1_2_1,0.000000,0.000000,80.000000", "F_1_2_1,0.050000,0.000000,80.000000"
    )
    assert_reported(model.folder, "0.05 mm apart (tolerance 0.01 mm)")
    model.replace(SPEC, "units:", "tolerances: {position: 0.1}\nunits:")
    assert cad2sim.load(model.folder).name == "planar_2r"


def _frames_for(spec: dict) -> dict:
    import numpy as np

    frames = {}
    for key in spec["joints"]:
        i, j = key.split("-")
        frames[f"F_{i}_{j}_{i}"] = np.eye(4)
        frames[f"F_{i}_{j}_{j}"] = np.eye(4)
    return frames


# --- closed loops -------------------------------------------------------------------------

LOOP = "    joints: [1-2, 2-3, 3-4, 1-4]\n    inputs: [q_1_2]\n    solver: auto"
BROKEN_FOURBAR = {
    "cut joint in no substructure": (
        "substructures:",
        "unused:",
        ["joint 3-4 is not in the tree, so it closes a loop, but it belongs to no substructure"],
    ),
    "substructure without its cut joint": (
        "joints: [1-2, 2-3, 3-4, 1-4]",
        "joints: [1-2, 2-3, 1-4]",
        ["substructure linkage: holds no cut joint"],
    ),
    "loop joint left out": (
        "joints: [1-2, 2-3, 3-4, 1-4]",
        "joints: [1-2, 3-4, 1-4]",
        ["substructure linkage: the loop of cut joint 3-4 also runs through 2-3"],
    ),
    "input not a variable of the loop": (
        "inputs: [q_1_2]",
        "inputs: [q_1_5]",
        ["input q_1_5 is not a variable of its joints; they have q_1_2, q_1_4, q_2_3"],
    ),
    "input on the cut joint": (
        "inputs: [q_1_2]",
        "inputs: [q_3_4]",
        ["input q_3_4 belongs to cut joint 3-4"],
    ),
    "too many inputs": (
        "inputs: [q_1_2]",
        "inputs: [q_1_2, q_1_4]",
        [
            "substructure linkage: its loops have 3 independent closure equations for 4 variables, "
            "so 1 degree(s) of freedom, but 2 input(s) (q_1_2, q_1_4) and 0 idle; give 1 in all"
        ],
    ),
    "unknown solver": (
        "solver: auto ",
        "solver: magic ",
        [
            "substructure linkage: unknown solver 'magic'; available: auto, fourbar, "
            "parallelogram, slider_crank"
        ],
    ),
    "plugin module missing": (
        "solver: auto ",
        "solver: 'nowhere:Solver' ",
        ["solver 'nowhere:Solver': cannot import nowhere: ModuleNotFoundError"],
    ),
    "cut joint frames apart at the CAD pose": (
        None,
        None,
        ["joint 3-4: origins of F_3_4_3 and F_3_4_4 are"],
    ),
}


@pytest.mark.parametrize("case", sorted(BROKEN_FOURBAR))
def test_broken_loop_is_reported(case, example_copy):
    old, new, expected = BROKEN_FOURBAR[case]
    model = example_copy("fourbar")
    if old is None:  # move the rocker's end of the cut joint by 0.5 mm
        rows = model.text(FRAMES).splitlines()
        row = next(r for r in rows if r.startswith("F_3_4_4,"))
        cells = row.split(",")
        cells[1] = f"{float(cells[1]) + 0.5:.12f}"
        model.replace(FRAMES, row, ",".join(cells))
    else:
        model.replace(SPEC, old, new)
    assert_reported(model.folder, *expected)


def test_singular_cad_pose_is_reported():
    import numpy as np

    # a four-bar drawn at a dead point: crank and coupler in line
    frames = {}
    points = {(1, 2): (0, 0), (2, 3): (0.1, 0), (3, 4): (0.4, 0), (1, 4): (0.4, 0.3)}
    for (i, j), (x, y) in points.items():
        T = np.eye(4)
        T[:2, 3] = x, y
        frames[f"F_{i}_{j}_{i}"] = frames[f"F_{i}_{j}_{j}"] = T
    spec = {
        "name": "dead",
        "links": {1: "a", 2: "b", 3: "c", 4: "d"},
        "joints": {k: {"type": "revolute"} for k in ("1-2", "2-3", "3-4", "1-4")},
        "tree": ["1-2", "2-3", "1-4"],
        "substructures": [
            {"name": "leg", "joints": ["1-2", "2-3", "3-4", "1-4"], "inputs": ["q_1_4"]}
        ],
    }
    with pytest.raises(
        cad2sim.ModelError,
        match=r"substructure leg: the inputs q_1_4 do not "
        r"determine the passive variables",
    ):
        cad2sim.build(spec, frames)


def test_idle_must_be_a_variable_of_the_loop(example_copy):
    model = example_copy("rssr")
    model.replace(SPEC, "idle: [q_2_3_3]", "idle: [q_1_2]")
    assert_reported(model.folder, "idle q_1_2 must be a variable of its joints and not an input")
    model.replace(SPEC, "idle: [q_1_2]", "idle: []")
    assert_reported(model.folder, "so 2 degree(s) of freedom, but 1 input(s) (q_1_2) and 0 idle")


@pytest.mark.parametrize(
    ("written", "value"),
    [("2e-06", 2e-06), ("1E3", 1000.0), (".5", 0.5), ("-0.", -0.0), ("1_000", 1000),
     ("1.5e+3", 1500.0), ("3", 3), ("-2.5E-2", -0.025)],
)  # fmt: skip
def test_numbers_in_every_form_programs_write_them(tmp_path, written, value):
    from cad2sim.io.spec.yaml_file import read_yaml

    (tmp_path / "x.yaml").write_text(f"mass: {written}\nname: '2e-06'\n")
    data, problems = read_yaml(tmp_path / "x.yaml", "x.yaml")
    assert not problems and data["mass"] == value and isinstance(data["mass"], int | float)
    assert data["name"] == "2e-06"  # quoted: still a string


def test_an_exponent_mass_is_read_as_the_number_it_is(tmp_path):
    import shutil

    from conftest import EXAMPLES

    model = tmp_path / "m"
    shutil.copytree(EXAMPLES / "planar_2r", model)
    dynamics = model / "dynamics.yaml"
    dynamics.write_text(dynamics.read_text().replace("mass: 4.8384", "mass: 48384E-4", 1))
    mech = cad2sim.load(model)
    assert mech.model.inertials[1].mass == pytest.approx(4.8384, rel=1e-15)


def test_the_yaml_bound_measures_aliases_not_size(tmp_path):
    """A large spec (an imported 10 000-joint robot's: 150 000 values written out) is read; a
    small file that its aliases expand past the bound is refused."""
    from cad2sim.io.spec.yaml_file import MAX_VALUES, read_yaml

    big = tmp_path / "big.yaml"
    big.write_text("values:\n" + "".join(f"  - [{k}, {k + 1}, {k + 2}]\n" for k in range(50_000)))
    data, problems = read_yaml(big, "big.yaml")
    assert not problems and len(data["values"]) == 50_000
    bomb = tmp_path / "bomb.yaml"
    levels = ["a0: &a0 [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]"]
    levels += [f"a{k}: &a{k} [{', '.join([f'*a{k - 1}'] * 10)}]" for k in range(1, 6)]
    bomb.write_text("\n".join(levels) + "\n")
    data, problems = read_yaml(bomb, "bomb.yaml")
    assert data is None and f"more than {MAX_VALUES} values through its aliases" in str(problems[0])
