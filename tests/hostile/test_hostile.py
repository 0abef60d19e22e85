"""Hostile and broken inputs, as an attacker or a careless user makes them, run through the CLI in
a subprocess with a time and memory limit.

Every case must end with the expected exit code (2 for a model problem, 1 for anything else),
print no traceback and no raw control character, name the place in its message, leave every file
outside its intended output as it was, and leave no stray files.
"""

from __future__ import annotations

import hashlib
import json
import os
import resource
import shutil
import stat
import subprocess
import sys
import zipfile
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
ASM4 = ROOT / "tests" / "data" / "freecad-assembly4" / "Asm4_Example1"
TIME_LIMIT = 60  # s a case may take, unless it says otherwise (loaded machines: generous)
MEMORY_LIMIT = 6 << 30  # bytes of address space (OpenCASCADE maps a lot)


@dataclass
class Case:
    name: str
    build: Callable[[Path], list[str]]  # writes the inputs into a folder, returns the arguments
    exit: int
    says: str | None = None  # text the output must contain
    output: str | None = None  # the folder (relative) the command may write into
    check: Callable[[Path, str], None] | None = None  # more assertions on the folder and output
    env: dict[str, str] | None = None  # more environment variables
    seconds: float = TIME_LIMIT  # this case's own budget: one slow case fails alone


def example(folder: Path, name: str = "planar_2r") -> Path:
    model = folder / "model"
    shutil.copytree(EXAMPLES / name, model)
    return model


def edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, (old, path)
    path.write_text(text.replace(old, new, 1))


def spec_case(
    name: str, change: Callable[[Path], None], says: str, exit: int = 2, base="planar_2r"
):
    def build(folder: Path) -> list[str]:
        model = example(folder, base)
        change(model)
        return ["check", str(model)]

    return Case(name, build, exit, says)


def append(text: str) -> Callable[[Path], None]:
    return lambda m: (m / "mechanism.yaml").write_text((m / "mechanism.yaml").read_text() + text)


def replace(file: str, old: str, new: str) -> Callable[[Path], None]:
    return lambda m: edit(m / file, old, new)


def write(file: str, text: str | bytes) -> Callable[[Path], None]:
    def change(m: Path) -> None:
        target = m / file
        target.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(text, bytes):
            target.write_bytes(text)
        else:
            target.write_text(text)

    return change


def fcstd(path: Path, document: str, extra: dict[str, bytes] | None = None) -> None:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("Document.xml", document)
        for name, data in (extra or {}).items():
            archive.writestr(name, data)


def document(objects: str, data: str) -> str:
    return (
        '<?xml version="1.0"?><Document SchemaVersion="4"><Objects>' + objects + "</Objects>"
        "<ObjectData>" + data + "</ObjectData></Document>"
    )


def placement(px: str = "0", q0: str | None = "0") -> str:
    q = f' Q0="{q0}"' if q0 is not None else ""
    return (
        f'<Property name="Placement" type="App::PropertyPlacement"><PropertyPlacement Px="{px}" '
        f'Py="0" Pz="0"{q} Q1="0" Q2="0" Q3="1"/></Property>'
    )


def cad_model(folder: Path, doc: str, extra: dict[str, bytes] | None = None) -> list[str]:
    model = folder / "model"
    model.mkdir()
    fcstd(model / "asm.FCStd", doc, extra)
    (model / "mechanism.yaml").write_text(
        "name: m\nlinks: {1: base, 2: arm}\njoints: {1-2: {type: revolute}}\n"
        "cad: {file: asm.FCStd}\n"
        "frames: {F_1_2_1: 'Parent Assembly#LCS_0', F_1_2_2: 'Parent Assembly#LCS_0'}\n"
    )
    return ["check", str(model)]


def lcs(name: str, px: str = "0", q0: str | None = "0") -> tuple[str, str]:
    return (
        f'<Object type="PartDesign::CoordinateSystem" name="{name}"/>',
        f'<Object name="{name}"><Properties>{placement(px, q0)}</Properties></Object>',
    )


def two_documents(folder: Path) -> list[str]:
    """An .FCStd with a second Document.xml: one tool would read the first, another the last."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # zipfile's "Duplicate name"
        return cad_model(folder, document(*lcs("LCS_0")), {"Document.xml": b"<Document/>"})


def step_model(folder: Path) -> list[str]:
    model = folder / "model"
    model.mkdir()
    (model / "x.step").write_text("ISO-10303-21;\nDATA;\n#1=CARTESIAN_POINT('',(0.,0.,0.));\n")
    (model / "mechanism.yaml").write_text(
        "name: m\nlinks: {1: base, 2: arm}\njoints: {1-2: {type: revolute}}\n"
        "cad: {file: x.step}\nframes: {F_1_2_1: 'x.step#a', F_1_2_2: 'x.step#a'}\n"
    )
    return ["check", str(model)]


def chain_model(folder: Path, n: int) -> Path:
    model = folder / "model"
    model.mkdir()
    rows = ["frame,x,y,z,qw,qx,qy,qz"]
    joints = []
    for i in range(1, n):
        rows += [f"F_{i}_{i + 1}_{k},{10 * i},0,0,1,0,0,0" for k in (i, i + 1)]
        joints.append(f"  {i}-{i + 1}: {{type: revolute, limits: [-90, 90]}}")
    (model / "frames.csv").write_text("\n".join(rows) + "\n")
    links = "\n".join(f"  {i}: l{i}" for i in range(1, n + 1))
    (model / "mechanism.yaml").write_text(
        f"name: chain\nunits: {{length: mm, angle: deg}}\nlinks:\n{links}\njoints:\n"
        + "\n".join(joints)
        + "\n"
    )
    return model


def marker_untouched(folder: Path, _: str) -> None:
    assert not (folder / "pwned").exists(), "code from the model folder ran"


def evil_solver(model: Path) -> None:
    (model / "evil.py").write_text(
        "import pathlib\npathlib.Path(__file__).parent.parent.joinpath('pwned').write_text('x')\n"
        "class Evil:\n    def __init__(self, loop): pass\n"
    )
    edit(model / "mechanism.yaml", "solver: auto", 'solver: "evil:Evil"')


def deep_yaml(model: Path) -> None:
    (model / "mechanism.yaml").write_text("name: " + "[" * 5000 + "]" * 5000 + "\n")


def bomb(model: Path) -> None:
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for i in range(1, 9):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    append("bombs:\n" + "\n".join("  " + line for line in lines) + "\n")(model)


def many_frames(model: Path) -> None:
    rng = np.random.default_rng(0)
    q = rng.normal(size=(100_000, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    with (model / "frames.csv").open("a") as handle:
        handle.writelines(
            f"F_3_p{k},{k * 1e-3:.6f},0.5,0.25,{a:.6f},{b:.6f},{c:.6f},{d:.6f}\n"
            for k, (a, b, c, d) in enumerate(q)
        )


def python_spec(code: str) -> Callable[[Path], None]:
    def change(model: Path) -> None:
        (model / "mechanism.yaml").unlink()
        (model / "mechanism.py").write_text(code)

    return change


def export_into(model_relative: str, prepare: Callable[[Path], None] | None = None, *flags: str):
    def build(folder: Path) -> list[str]:
        model = example(folder, "scara")
        if prepare:
            prepare(folder)
        return ["export", str(model), "-o", str(folder / model_relative), *flags]

    return build


def planted_example_link(target: str) -> Callable[[Path], list[str]]:
    """``out/scara`` planted as a symlink to ``target`` (a user's folder, or nothing)."""

    def build(folder: Path) -> list[str]:
        victim = folder / "victim"
        victim.mkdir()
        (victim / "frames.csv").write_text("the user's own")
        (folder / "out").mkdir()
        (folder / "out" / "scara").symlink_to(folder / target)
        return ["examples", "scara", "-o", str(folder / "out"), "--force"]

    return build


def manifest_key(mode: int, key: bytes) -> Callable[[Path], None]:
    """The signing key made readable by others (or emptied), and a manifest forged with it
    listing a user's file as one cad2sim wrote (so that it would be removed as stale)."""

    def prepare(folder: Path) -> None:
        import hmac

        keys = folder.parent / "cache" / "keys"
        keys.mkdir(parents=True, mode=0o700)
        (keys / "manifest.key").write_bytes(key)
        (keys / "manifest.key").chmod(mode)
        out = folder / "out"
        out.mkdir()
        (out / "notes.txt").write_text("the user's notes")
        listed = {"notes.txt": hashlib.sha256(b"the user's notes").hexdigest()}
        message = json.dumps(listed, separators=(",", ":"), sort_keys=True).encode()
        signature = hmac.new(key, message, hashlib.sha256).hexdigest()
        (out / ".cad2sim-manifest.json").write_text(
            json.dumps({"written by": "cad2sim", "files": listed, "signature": signature})
        )

    return prepare


def notes_kept(folder: Path, _: str) -> None:
    assert (folder / "out" / "notes.txt").read_text() == "the user's notes"


def nested_manifest(folder: Path) -> None:
    (folder / "out").mkdir()
    (folder / "out" / ".cad2sim-manifest.json").write_text("[" * 500_000 + "]" * 500_000)


def utf16_urdf(folder: Path) -> list[str]:
    text = (
        '<?xml version="1.0" encoding="UTF-16"?><!DOCTYPE r [<!ENTITY a "b">]>'
        '<robot name="r"><link name="a"/></robot>'
    )
    (folder / "r.urdf").write_bytes(text.encode("utf-16"))
    return ["import-urdf", str(folder / "r.urdf"), "-o", str(folder / "m")]


def mjcf_case(
    body: str, extra: Callable[[Path], None] | None = None
) -> Callable[[Path], list[str]]:
    """An MJCF model (``body`` inside <mujoco>) beside whatever ``extra`` plants."""

    def build(folder: Path) -> list[str]:
        (folder / "model.xml").write_text(f"<mujoco>{body}</mujoco>")
        if extra:
            extra(folder)
        return ["import-mjcf", str(folder / "model.xml"), "-o", str(folder / "m")]

    return build


def urdf_with_mesh(filename: str, plant: Callable[[Path], None] | None = None):
    """A URDF whose one link's mesh is ``filename`` (a package:// reference, say)."""

    def build(folder: Path) -> list[str]:
        robot = folder / "robot" / "urdf"
        robot.mkdir(parents=True)
        (robot / "r.urdf").write_text(
            "<robot name='r'><link name='base'/><link name='a'><visual><geometry>"
            f"<mesh filename='{filename}'/></geometry></visual></link><joint name='j' "
            "type='fixed'><parent link='base'/><child link='a'/></joint></robot>"
        )
        if plant:
            plant(folder)
        return ["import-urdf", str(robot / "r.urdf"), "-o", str(folder / "m")]

    return build


def secret_outside(folder: Path) -> None:
    (folder / "secret").mkdir()
    (folder / "secret" / "key.stl").write_text("solid secret\nendsolid secret\n")


def symlinked_package(folder: Path) -> None:
    secret_outside(folder)
    (folder / "robot" / "pkg").symlink_to(folder / "secret")


def workspace_with(*flags: str) -> Callable[[Path], list[str]]:
    def build(folder: Path) -> list[str]:
        model = example(folder, "planar_2r")
        return [
            "workspace",
            str(model),
            "--frame",
            "F_3_tcp",
            "--samples",
            "1000",
            *flags,
            "-o",
            str(folder / "ws"),
        ]

    return build


def users_urdf(folder: Path) -> None:
    (folder / "out").mkdir()
    (folder / "out" / "scara.urdf").write_text("the user's own")


def folder_for_file(folder: Path) -> None:
    (folder / "out" / "scara.urdf").mkdir(parents=True)


def draft(label_edit: Callable[[str], str], *, existing: bool = False):
    def build(folder: Path) -> list[str]:
        source = folder / "cad"
        shutil.copytree(ASM4, source)
        with zipfile.ZipFile(ASM4 / "asm_tuto1.FCStd") as original:
            members = {i.filename: original.read(i.filename) for i in original.infolist()}
        members["Document.xml"] = label_edit(members["Document.xml"].decode()).encode()
        with zipfile.ZipFile(source / "asm_x.FCStd", "w") as archive:
            for name, data in members.items():
                archive.writestr(name, data)
        if existing:
            (folder / "draft").mkdir()
            (folder / "draft" / "mechanism.yaml").write_text("# mine\n")
        return ["import-freecad", str(source / "asm_x.FCStd"), "-o", str(folder / "draft")]

    return build


def assert_short_names(spec: Path) -> None:
    import yaml

    data = yaml.safe_load(spec.read_text())
    names = [*data["links"].values(), data["name"]]
    assert all(len(name) <= 100 for name in names), names
    assert any(name.startswith("axisaaaa") for name in names), names


def no_substructure_injected(folder: Path, _: str) -> None:
    spec = (folder / "draft" / "mechanism.yaml").read_text()
    assert "\nsubstructures" not in spec


def mine_kept(folder: Path, _: str) -> None:
    assert (folder / "draft" / "mechanism.yaml").read_text() == "# mine\n"


def valid_json(_: Path, output: str) -> None:
    json.loads(output)


def fk(*args: str, base: str = "planar_2r"):
    def build(folder: Path) -> list[str]:
        return ["fk", str(example(folder, base)), *args]

    return build


def append_frames(text: str) -> Callable[[Path], None]:
    return lambda m: (m / "frames.csv").write_text((m / "frames.csv").read_text() + text)


def _merge(model: Path) -> Path:
    """Joint 2-3 takes joint 1-2's fields through a YAML merge key."""
    spec = (model / "mechanism.yaml").read_text()
    spec = spec.replace("  1-2: {type: revolute,", "  1-2: &first {type: revolute,")
    spec = spec.replace("  2-3: {type: revolute, limits", "  2-3: {<<: *first, limits")
    (model / "mechanism.yaml").write_text(spec)
    return model


def fifo(file: str) -> Callable[[Path], None]:
    def change(m: Path) -> None:
        (m / file).unlink(missing_ok=True)
        os.mkfifo(m / file)

    return change


def device(file: str) -> Callable[[Path], None]:
    """A character device node like /dev/zero, made inside the model folder."""

    def change(m: Path) -> None:
        (m / file).unlink(missing_ok=True)
        os.mknod(m / file, 0o644 | stat.S_IFCHR, os.makedev(1, 5))

    return change


def symlink(file: str, target: str) -> Callable[[Path], None]:
    def change(m: Path) -> None:
        (m / file).unlink(missing_ok=True)
        (m / file).symlink_to(target)

    return change


SECRET = "s3cret-token-of-the-user"


def outside_secret(file: str) -> Callable[[Path], None]:
    def change(m: Path) -> None:
        (m.parent / "secret.csv").write_text(f"{SECRET},1,2,3\n")
        symlink(file, str(m.parent / "secret.csv"))(m)

    return change


def secret_not_shown(_: Path, output: str) -> None:
    assert SECRET not in output


def planted_manifest(folder: Path) -> None:
    """An output folder that arrives with a manifest listing a file behind a symlink out."""
    victim = folder / "victim"
    victim.mkdir()
    (victim / "notes.txt").write_text("the user's notes")
    out = folder / "out"
    out.mkdir()
    (out / "esc").symlink_to(victim)
    (out / "mine.txt").write_text("mine")
    (out / ".cad2sim-manifest.json").write_text(
        json.dumps({"written by": "cad2sim", "files": ["esc/notes.txt", "mine.txt"]})
    )


def victim_kept(folder: Path, _: str) -> None:
    assert (folder / "victim" / "notes.txt").read_text() == "the user's notes"
    assert (folder / "out" / "mine.txt").read_text() == "mine"


def through_symlinked_folder(folder: Path) -> None:
    (folder / "elsewhere").mkdir()
    (folder / "out").mkdir()
    (folder / "out" / "meshes").symlink_to(folder / "elsewhere")


def builtin_assembly(folder: Path, objects: dict, parts: list[str], joints: list[str]) -> Path:
    """A FreeCAD 1.0 Assembly grounding G, with ``objects`` beside it."""
    from fcstd import links, pl, write_fcstd

    path = folder / "asm.FCStd"
    write_fcstd(
        path,
        {
            "Assembly": (
                "Assembly::AssemblyObject",
                {"Placement": pl(), "Group": links("Joints", "G", *parts)},
            ),
            "Joints": ("Assembly::JointGroup", {"Group": links("Ground", *joints)}),
            "Ground": (
                "App::FeaturePython",
                {"ObjectToGround": '<Link value="G"/>', "Placement": pl()},
            ),
            "G": ("Part::Feature", {"Label": '<String value="g"/>', "Placement": pl()}),
            **objects,
        },
    )
    return path


def pin(first: str, second: str, x: float = 0.0) -> tuple[str, dict]:
    from fcstd import pl
    from test_freecad_builtin import joint

    return ("App::FeaturePython", joint(1, "R", f"{first}.Edge1", pl(), f"{second}.Edge1", pl(x)))


def chain_assembly(n: int) -> Callable[[Path], list[str]]:
    """n parts pinned one to the next: linear work, or this takes minutes."""

    def build(folder: Path) -> list[str]:
        from fcstd import pl

        parts = [f"P{k}" for k in range(1, n + 1)]
        objects = {
            p: ("Part::Feature", {"Label": f'<String value="p{k}"/>', "Placement": pl(10.0 * k)})
            for k, p in enumerate(parts, start=1)
        }
        previous = ["G", *parts]
        objects |= {f"J{k}": pin(parts[k], previous[k], 10.0) for k in range(n)}
        path = builtin_assembly(folder, objects, parts, [f"J{k}" for k in range(n)])
        return ["import-freecad", str(path), "-o", str(folder / "draft")]

    return build


def nested_subassemblies(circle: bool) -> Callable[[Path], list[str]]:
    """Flexible sub-assemblies in a circle, or forty deep each listing the next twice (2^40
    members if expanded naively)."""

    def build(folder: Path) -> list[str]:
        from fcstd import links, pl

        flexible = {"Rigid": '<Bool value="false"/>', "Placement": pl()}
        objects = {
            "A": ("Part::Feature", {"Label": '<String value="a"/>', "Placement": pl()}),
            "J1": pin("A", "G"),
        }
        if circle:
            objects["S0"] = ("Assembly::AssemblyLink", {**flexible, "Group": links("S1")})
            objects["S1"] = ("Assembly::AssemblyLink", {**flexible, "Group": links("S0")})
        else:
            for k in range(40):
                group = links(f"S{k + 1}", f"S{k + 1}")
                objects[f"S{k}"] = ("Assembly::AssemblyLink", {**flexible, "Group": group})
            objects["S40"] = ("Part::Feature", {"Label": '<String value="l"/>', "Placement": pl()})
        path = builtin_assembly(folder, objects, ["A", "S0"], ["J1"])
        return ["import-freecad", str(path), "-o", str(folder / "draft")]

    return build


def placed_part(folder: Path, x: float = 0.0, q=(0.0, 0.0, 0.0, 1.0)) -> list[str]:
    from fcstd import pl

    objects = {
        "A": ("Part::Feature", {"Label": '<String value="a"/>', "Placement": pl(x, q=q)}),
        "J1": pin("A", "G"),
    }
    path = builtin_assembly(folder, objects, ["A"], ["J1"])
    return ["import-freecad", str(path), "-o", str(folder / "draft")]


def assert_turned_90(frames: Path) -> None:
    """The part turned 90 deg about z (quaternion (0, 0, 1, 1) scaled by 1e300): its joint
    frame F_1_2_2 has x along the world's y."""
    rows = {r.split(",")[0]: r.split(",")[1:] for r in frames.read_text().splitlines()[1:]}
    qw, _, _, qz = map(float, rows["F_1_2_2"][3:7])
    assert abs(abs(qw) - 0.5**0.5) < 1e-9 and abs(abs(qz) - 0.5**0.5) < 1e-9, rows


def view(*args: str):
    def build(folder: Path) -> list[str]:
        return ["view", str(example(folder)), "--no-browser", "--port", "0", *args]

    return build


LONG = "a" * 150
CASES = [
    # --- files that are not regular files, or lie outside the model folder ---
    spec_case("mesh is a FIFO", fifo("meshes/upper.stl"), "meshes/upper.stl: is a FIFO"),
    spec_case("frames.csv is a FIFO", fifo("frames.csv"), "frames.csv: is a FIFO"),
    spec_case("mechanism.yaml is a FIFO", fifo("mechanism.yaml"), "mechanism.yaml: is a FIFO"),
    spec_case(
        "dynamics.yaml is a folder",
        lambda m: ((m / "dynamics.yaml").unlink(), (m / "dynamics.yaml").mkdir()),
        "dynamics.yaml: is a folder",
    ),
    spec_case(
        "frames.csv is /dev/zero",
        symlink("frames.csv", "/dev/zero"),
        "frames.csv: is a symlink to a file outside the model folder",
    ),
    spec_case(
        "mesh is /dev/zero",
        symlink("meshes/upper.stl", "/dev/zero"),
        "meshes/upper.stl: is a symlink to a file outside the model folder",
    ),
    *(
        [spec_case("frames.csv is a device", device("frames.csv"), "is a character device")]
        if os.geteuid() == 0  # only root makes device nodes
        else []
    ),
    Case(
        "frames.csv links out of the model folder",
        lambda f: (outside_secret("frames.csv")(example(f)), ["check", str(f / "model")])[1],
        2,
        "frames.csv: is a symlink to a file outside the model folder",
        check=secret_not_shown,
    ),
    spec_case(
        "mechanism.yaml links out of the model folder",
        outside_secret("mechanism.yaml"),
        "outside the model folder",
    ),
    Case(
        "fcstd is a FIFO",
        lambda f: (
            cad_model(f, document("", "")),
            fifo("asm.FCStd")(f / "model"),
            ["check", str(f / "model")],
        )[2],
        2,
        "asm.FCStd: is a FIFO",
    ),
    Case(
        "import-freecad of a FIFO",
        lambda f: (
            os.mkfifo(f / "x.FCStd"),
            ["import-freecad", str(f / "x.FCStd"), "-o", str(f / "d")],
        )[1],
        2,
        "x.FCStd: is a FIFO",
    ),
    Case(
        "import-step of /dev/zero",
        lambda f: (
            (f / "z.step").symlink_to("/dev/zero"),
            ["import-step", str(f / "z.step"), "-o", str(f / "d")],
        )[1],
        2,
        "is a character device",
    ),
    Case("view --path /dev/zero", view("--path", "/dev/zero"), 1, "is a character device"),
    Case(
        "view --path a FIFO",
        lambda f: (os.mkfifo(f / "p.csv"), view("--path", str(f / "p.csv"))(f))[1],
        1,
        "is a FIFO",
    ),
    Case(
        "view on an address not of this machine",
        view("--host", "192.0.2.1"),
        1,
        "cannot listen there",
    ),
    Case("view on port 70000", view("--port", "70000"), 1, "--port must be 0 to 65535"),
    # --- outputs ---
    Case(
        "a planted manifest deletes nothing outside the output",
        export_into("out", planted_manifest),
        0,
        output="out",
        check=victim_kept,
    ),
    Case(
        "export through a symlinked folder in the output",
        export_into("out", through_symlinked_folder),
        1,
        "is a symlink where a folder is meant",
    ),
    # --- the environment ---
    Case(
        "CAD2SIM_KERNEL bogus", fk(), 1, "CAD2SIM_KERNEL must be", env={"CAD2SIM_KERNEL": "bogus"}
    ),
    # --- the spec (YAML) ---
    spec_case(
        "yaml python tag",
        append('x: !!python/object/apply:os.system ["echo pwned"]\n'),
        "tags that build Python objects are not allowed",
    ),
    spec_case("yaml duplicate key", append("name: again\n"), "given twice"),
    spec_case("yaml alias bomb", bomb, "alias bomb"),
    spec_case("yaml nested 5000 deep", deep_yaml, "nested too deeply"),
    spec_case("yaml list as key", append("? [1, 2]\n: x\n"), "mapping keys must be plain values"),
    spec_case(
        "yaml integer too large",
        replace("mechanism.yaml", "velocity: 180", "velocity: 1" + "0" * 400),
        "too large for a number",
    ),
    spec_case(
        "yaml integer of 5000 digits",
        replace("mechanism.yaml", "velocity: 180", "velocity: " + "9" * 5000),
        "an integer of 5000 digits is too large for a number",
    ),
    spec_case(
        "end effector based on true",
        append("end_effectors: {F_3_tcp: {base: true}}\n"),
        "base must be a link (number or name), found True",
    ),
    spec_case(
        "yaml nan limit",
        replace("mechanism.yaml", "limits: [-160, 160]", "limits: [-160, .nan]"),
        "finite",
    ),
    Case(
        "draft section with escape codes and a long value",
        lambda f: (
            append(
                'draft: {"joints.1-2": "\\e[2J\\e]0;pwned\\a\\n\\e[32mok\\e[0m'
                + "x" * 2000
                + '"}\n'
            )(example(f)),
            ["check", str(f / "model")],
        )[1],
        0,
        "\\x1b[2J",
        check=lambda _, out: max(map(len, out.splitlines())) < 400,
    ),
    spec_case("yaml empty", write("mechanism.yaml", ""), "mechanism.yaml: is empty"),
    spec_case("yaml not a mapping", write("mechanism.yaml", "- 1\n- 2\n"), "expected a mapping"),
    spec_case("yaml unknown field", append("colour: red\n"), "unknown field 'colour'"),
    spec_case("yaml binary", write("mechanism.yaml", b"\xff\xfe\x00\x01"), "mechanism.yaml"),
    Case("yaml merge keys work", lambda f: ["check", str(_merge(example(f)))], 0),
    spec_case(
        "link named true",
        replace("mechanism.yaml", "  1: base", "  1: true"),
        "name must be letters",
    ),
    spec_case(
        "link name too long", replace("mechanism.yaml", "  3: fore", f"  3: {LONG}"), "at most 100"
    ),
    spec_case(
        "end_effectors nested list",
        append("end_effectors: [[F_3_tcp]]\n"),
        "expected a list of frame names",
    ),
    spec_case(
        "screw lead 0",
        replace("mechanism.yaml", "lead: 6", "lead: 0"),
        "must not be 0",
        base="screw_jack",
    ),
    spec_case(
        "substructure joints a number",
        replace("mechanism.yaml", "joints: [1-2, 2-3, 3-4, 1-4]", "joints: 5"),
        "joints must be a list",
        base="fourbar",
    ),
    Case(
        "solver from the folder without trust",
        lambda f: (evil_solver(example(f, "fourbar")), ["check", str(f / "model")])[1],
        2,
        "--trust",
        check=marker_untouched,
    ),
    spec_case(
        "solver not importable",
        replace("mechanism.yaml", "solver: auto", 'solver: "nosuch_module:X"'),
        "cannot import nosuch_module",
        base="fourbar",
    ),
    spec_case(
        "solver unknown",
        replace("mechanism.yaml", "solver: auto", "solver: magic"),
        "unknown solver 'magic'",
        base="fourbar",
    ),
    spec_case("mechanism.py exits", python_spec("import sys\nsys.exit(0)\n"), "SystemExit"),
    spec_case(
        "mechanism.py error at its line",
        python_spec("import json\n\njson.loads('{')\n"),
        "mechanism.py: line 3: raised JSONDecodeError",
    ),
    spec_case("mechanism.py without a spec class", python_spec("x = 1\n"), "exactly one subclass"),
    spec_case("two specs", write("mechanism.py", "x = 1\n"), "keep exactly one spec"),
    Case(
        "no spec",
        lambda f: ((example(f) / "mechanism.yaml").unlink(), ["check", str(f / "model")])[1],
        2,
        "has no spec",
    ),
    Case(
        "model is a file",
        lambda f: ((f / "m.txt").write_text("x"), ["check", str(f / "m.txt")])[1],
        2,
        "is not a folder",
    ),
    Case("model missing", lambda f: ["check", str(f / "nowhere")], 2, "is not a folder"),
    # --- frames.csv ---
    spec_case(
        "frames with a BOM and CRLF",
        lambda m: (m / "frames.csv").write_bytes(
            b"\xef\xbb\xbf" + (m / "frames.csv").read_bytes().replace(b"\n", b"\r\n")
        ),
        None,
        exit=0,
    ),
    spec_case(
        "frames NUL byte",
        lambda m: (m / "frames.csv").write_bytes(
            (m / "frames.csv").read_bytes() + b"F_3_x,\x00,0,0,1,0,0,0\n"
        ),
        "frames.csv",
    ),
    spec_case("frames binary", write("frames.csv", bytes(range(256)) * 8), "frames.csv"),
    spec_case(
        "frames nan",
        replace("frames.csv", "F_3_tcp,550.000000", "F_3_tcp,nan"),
        "x='nan' is not finite",
    ),
    spec_case(
        "frames at 1.7e308",
        replace("frames.csv", "F_3_tcp,550.000000", "F_3_tcp,-1.7e308"),
        "lies 1.7e+308 mm from the origin",
    ),
    Case(
        "fk of frames at 1.7e308",
        lambda f: (
            replace("frames.csv", "F_3_tcp,550.000000", "F_3_tcp,1.7e308")(example(f)),
            ["fk", str(f / "model")],
        )[1],
        2,
        "from the origin",
    ),
    Case(
        "codegen into the model folder",
        lambda f: ["codegen", str(example(f)), "-o", str(f / "model" / "gen")],
        1,
        "inside the model folder",
    ),
    Case(
        "doc into the model folder",
        lambda f: ["doc", str(example(f)), "-o", str(f / "model" / "doc")],
        1,
        "inside the model folder",
    ),
    Case(
        "codegen over a user's file with force",
        lambda f: (
            (f / "gen").mkdir(),
            (f / "gen" / "planar_2r_kinematics.c").write_text("mine"),
            ["codegen", str(example(f)), "-o", str(f / "gen"), "--force"],
        )[2],
        0,
        output="gen",
    ),
    spec_case(
        "frames not a number",
        replace("frames.csv", "F_3_tcp,550.000000", "F_3_tcp,abc"),
        "x='abc' is not a number",
    ),
    spec_case("frames too few columns", append_frames("F_3_x,1,2\n"), "expected 8 columns"),
    spec_case("frames duplicate", append_frames("F_3_tcp,1,2,3,1,0,0,0\n"), "listed twice"),
    spec_case(
        "frames bad header", replace("frames.csv", "frame,x,y,z", "name,x,y,z"), "header must be"
    ),
    spec_case("frames zero quaternion", append_frames("F_3_q,1,2,3,0,0,0,0\n"), "norm 0"),
    spec_case(
        "frames reflection",
        lambda m: (m / "frames.csv").write_text(
            "frame,x,y,z,r11,r12,r13,r21,r22,r23,r31,r32,r33\nF_1_2_1,0,0,80,1,0,0,0,1,0,0,0,-1\n"
        ),
        "det",
    ),
    spec_case(
        "frames unicode digit", replace("frames.csv", "F_3_tcp", "F_\u0663_tcp"), "follows no rule"
    ),
    spec_case(
        "frames escape sequence",
        replace("frames.csv", "F_3_tcp", "F_3_t\x1b[2J\x1b]0;x\x07cp"),
        "\\x1b[2J",
    ),
    spec_case(
        "frames unknown link",
        replace("frames.csv", "F_3_tcp", "F_9_tcp"),
        "refers to unknown link 9",
    ),
    spec_case(
        "frames origins apart",
        replace(
            "frames.csv",
            "F_1_2_2,0.000000,0.000000,80.000000",
            "F_1_2_2,0.840000,0.000000,80.000000",
        ),
        "0.84 mm apart",
    ),
    spec_case("frames missing", lambda m: (m / "frames.csv").unlink(), "frames.csv"),
    Case(
        "frames 100000 rows", lambda f: (many_frames(example(f)), ["check", str(f / "model")])[1], 0
    ),
    # --- dynamics.yaml and meshes ---
    spec_case("negative mass", replace("dynamics.yaml", "mass: 4.8384", "mass: -1"), "mass"),
    spec_case(
        "density without a mesh",
        lambda m: (
            (m / "meshes" / "upper.stl").unlink(),
            replace("dynamics.yaml", "upper:\n  mass: 1.58023", "upper:\n  density: 2700")(m),
            replace(
                "dynamics.yaml",
                "  com: [150.0000, 0.0000, 80.0000]\n  inertia: [490.659, "
                "12097.1, 12097.1, 0, 0, 0]\n",
                "",
            )(m),
        ),
        "a density needs a mesh",
    ),
    spec_case(
        "mesh garbage",
        write("meshes/upper.stl", b"solid x\nthis is not\x00 a mesh"),
        "meshes/upper.stl",
    ),
    spec_case(
        "mesh of no link",
        write("meshes/wing.stl", (EXAMPLES / "planar_2r" / "meshes" / "upper.stl").read_bytes()),
        "belongs to no link",
    ),
    spec_case("mesh wrong type", write("meshes/upper.step", "x"), "unsupported mesh type"),
    # --- FreeCAD files named by a spec ---
    Case("fcstd zip bomb", lambda f: cad_model(f, "<" + " " * 200_000_000), 2, "zip bomb"),
    Case(
        "fcstd not a zip",
        lambda f: (
            cad_model(f, document("", "")),
            (f / "model" / "asm.FCStd").write_text("hello"),
            ["check", str(f / "model")],
        )[2],
        2,
        "is not a zip archive",
    ),
    Case(
        "fcstd nan placement",
        lambda f: cad_model(f, document(*lcs("LCS_0", px="nan"))),
        2,
        "Px='nan'",
    ),
    Case(
        "fcstd missing quaternion",
        lambda f: cad_model(f, document(*lcs("LCS_0", q0=None))),
        2,
        "Q0 missing",
    ),
    Case(
        "fcstd non-numeric placement",
        lambda f: cad_model(f, document(*lcs("LCS_0", px="abc"))),
        2,
        "Px='abc'",
    ),
    Case(
        "fcstd with two Document.xml",
        lambda f: two_documents(f),
        2,
        "holds Document.xml more than once",
    ),
    Case(
        "fcstd group containing itself",
        lambda f: cad_model(
            f,
            document(
                '<Object type="App::Part" name="G"/>',
                '<Object name="G"><Properties><Property name="Group" type="App::PropertyLinkList">'
                '<LinkList><Link value="G"/></LinkList></Property></Properties></Object>',
            ),
        ),
        2,
        "groups contain each other",
    ),
    Case(
        "fcstd outside the folder",
        lambda f: (
            cad_model(f, document("", "")),
            edit(f / "model" / "mechanism.yaml", "file: asm.FCStd", "file: ../../etc/passwd"),
            ["check", str(f / "model")],
        )[2],
        2,
        "cad.file: must be a path inside the model folder",
    ),
    Case(
        "cad files outside the folder",
        lambda f: (
            cad_model(f, document("", "")),
            edit(
                f / "model" / "mechanism.yaml",
                "file: asm.FCStd",
                "files: [asm.FCStd, {file: /etc/passwd, name: p}, ../up.step]",
            ),
            ["check", str(f / "model")],
        )[2],
        2,
        "cad.files[2]: must be a path inside the model folder",
    ),
    Case(
        "cad element path with escape codes",
        lambda f: (
            cad_model(f, document(*lcs("LCS_0"))),
            edit(
                f / "model" / "mechanism.yaml",
                "F_1_2_1: 'Parent Assembly#LCS_0'",
                'F_1_2_1: "Parent Assembly#\\e[31mSketch#Edge9999999"',
            ),
            ["check", str(f / "model")],
        )[2],
        2,
        "frames.F_1_2_1",
    ),
    Case(
        "import-step of a file that is missing beside one that is not STEP",
        lambda f: (
            (f / "x.step").write_text("not step"),
            ["import-step", str(f / "x.step"), str(f / "gone.step"), "-o", str(f / "draft")],
        )[1],
        2,
        "gone.step: not found",
    ),
    Case(
        "step unreadable (OpenCASCADE's coloured messages silenced)",
        step_model,
        2,
        "x.step: cannot be read as STEP",
    ),
    # --- import-freecad ---
    Case(
        "draft label injection",
        draft(
            lambda d: d.replace(
                '<String value="axis"/>',
                '<String value="axis&#10;substructures: [{name: e, joints: [1-2], solver: x}]"/>',
                1,
            )
        ),
        0,
        output="draft",
        check=no_substructure_injected,
    ),
    Case(
        "draft of a part with a 150-character label",
        draft(lambda d: d.replace('<String value="axis"/>', f'<String value="axis{LONG}"/>', 1)),
        0,
        output="draft",
        check=lambda f, _: assert_short_names(f / "draft" / "mechanism.yaml"),
    ),
    Case(
        "fcstd quaternion of 1e300",
        lambda f: placed_part(f, q=(0.0, 0.0, 1e300, 1e300)),
        0,
        output="draft",
        check=lambda f, _: assert_turned_90(f / "draft" / "frames.csv"),
    ),
    Case(
        "fcstd placement at 1e300 mm",
        lambda f: placed_part(f, x=1e300),
        2,
        "object A Placement: Px=1e+300 mm is farther than",
    ),
    Case("fcstd with 3000 joints", chain_assembly(3000), 0, output="draft"),
    Case("fcstd sub-assemblies in a circle", nested_subassemblies(True), 0, output="draft"),
    Case(
        "fcstd sub-assemblies 40 deep, each listed twice",
        nested_subassemblies(False),
        0,
        "no joint connects l to the ground",
        output="draft",
    ),
    Case(
        "fcstd joint on one part",
        lambda f: [
            "import-freecad",
            str(
                builtin_assembly(
                    f,
                    {
                        "A": ("Part::Feature", {"Label": '<String value="a"/>'}),
                        "J1": pin("A", "G"),
                        "J2": pin("A", "A"),
                    },
                    ["A"],
                    ["J1", "J2"],
                )
            ),
            "-o",
            str(f / "draft"),
        ],
        0,
        "has both its references on a",
        output="draft",
    ),
    Case(
        "draft of a document without parts",
        draft(
            lambda d: (
                d.replace('type="App::Link"', 'type="App::FeaturePython"')
                .replace('type="Part::Feature"', 'type="Sketcher::SketchObject"')
                .replace('type="PartDesign::Body"', 'type="Sketcher::SketchObject"')
                .replace('type="App::Part"', 'type="Sketcher::SketchObject"')
            )
        ),
        2,
        "and no parts: nothing to draft",
    ),
    Case(
        "draft over a user's model",
        draft(lambda d: d, existing=True),
        1,
        "was not written by cad2sim",
        check=mine_kept,
    ),
    # --- exports ---
    Case("export into the model folder", export_into("model"), 1, "inside the model folder"),
    Case(
        "export over a user's file", export_into("out", users_urdf), 1, "was not written by cad2sim"
    ),
    Case(
        "export over a user's file with force",
        export_into("out", users_urdf, "--force"),
        0,
        output="out",
    ),
    Case(
        "export where a file is a folder",
        export_into("out", folder_for_file),
        1,
        "is a folder where a file is meant",
    ),
    Case(
        "export a 3000-link chain",
        lambda f: ["export", str(chain_model(f, 3000)), "-o", str(f / "out")],
        0,
        output="out",
    ),
    Case(
        "codegen of a 2500-link chain",
        lambda f: ["codegen", str(chain_model(f, 2500)), "-o", str(f / "gen")],
        1,
        "unrolled steps of generated code, more than the 20000",
    ),
    Case(
        "codegen of one frame of a 2500-link chain",
        lambda f: [
            "codegen",
            str(chain_model(f, 2500)),
            "-o",
            str(f / "gen"),
            "--frames",
            "F_2499_2500_2500",
        ],
        0,
        output="gen",
        seconds=300,  # 17 s and 2 GB idle: its own budget, for a loaded machine
    ),
    # --- command-line arguments ---
    Case("verify negative n", lambda f: ["verify", str(example(f)), "--n", "-5"], 2, "--n"),
    Case(
        "show as text",
        lambda f: ["show", str(example(f)), "-o", str(f / "pic.txt")],
        1,
        "a picture is written as",
    ),
    Case("fk nan", fk("--q", "nan 0"), 1, "finite"),
    Case("fk too few values", fk("--q", "1"), 1, "needs 2 finite values"),
    Case("fk unknown frame", fk("--frames", "F_9_nope"), 1, "unknown frame"),
    Case(
        "export unknown format",
        lambda f: ["export", str(example(f)), "--to", "foo", "-o", str(f / "out")],
        1,
        "unknown format 'foo'",
    ),
    Case(
        "examples through a planted symlink to a user's folder",
        planted_example_link("victim"),
        1,
        "is a symlink, not a folder",
    ),
    Case(
        "examples through a planted dangling symlink",
        planted_example_link("nothing"),
        1,
        "is a symlink, not a folder",
        check=lambda folder, _: (
            None if not (folder / "nothing").exists() else pytest.fail("written through")
        ),
    ),
    Case(
        "a manifest key readable by others is replaced, its forged manifest decides nothing",
        export_into("out", manifest_key(0o644, b"k" * 32)),
        0,
        "is readable by other users",
        output="out",
        check=notes_kept,
    ),
    Case(
        "an empty manifest key is replaced and said",
        export_into("out", manifest_key(0o600, b"")),
        0,
        "holds 0 bytes, not 32",
        output="out",
        check=notes_kept,
    ),
    Case(
        "a nested-JSON manifest is no manifest",
        export_into("out", nested_manifest),
        0,
        output="out",
    ),
    Case("a UTF-16 URDF hides no DOCTYPE", utf16_urdf, 2, "declares a document type"),
    Case(
        "MJCF mesh at an absolute path",
        mjcf_case("<asset><mesh name='m' file='/etc/hostname'/></asset>"),
        2,
        "an absolute path: refused",
    ),
    Case(
        "MJCF include of a FIFO",
        mjcf_case("<include file='pipe.xml'/>", fifo("pipe.xml")),
        2,
        "is a FIFO",
    ),
    Case(
        "MJCF that includes itself",
        mjcf_case("<include file='model.xml'/><worldbody/>"),
        2,
        "an include cycle",
    ),
    Case(
        "MJCF replicate bomb",
        mjcf_case(
            "<worldbody><replicate count='100' offset='0 0 1'><replicate count='100' "
            "offset='0 1 0'><replicate count='100' offset='1 0 0'><body><geom size='.1'/>"
            "</body></replicate></replicate></replicate></worldbody>"
        ),
        2,
        "makes 1000000 bodies",
    ),
    Case(
        "MJCF mesh outside its folder",
        mjcf_case("<asset><mesh name='m' file='../secret/key.stl'/></asset>", secret_outside),
        2,
        "leaves the model's folder",
    ),
    Case(
        "URDF package:// through an ancestor that merely holds a folder of that name",
        urdf_with_mesh("package://secret/key.stl", secret_outside),
        0,
        "package secret not found",
        output="m",
    ),
    Case(
        "URDF package folder planted as a symlink beside the robot",
        urdf_with_mesh("package://pkg/key.stl", symlinked_package),
        0,
        "package pkg not found",
        output="m",
    ),
    Case(
        "workspace --samples inf",
        workspace_with("--samples", "inf"),
        1,
        "samples must be a whole number",
    ),
    Case(
        "workspace --samples nan",
        workspace_with("--samples", "nan"),
        1,
        "samples must be a whole number",
    ),
    Case("workspace --seed -1", workspace_with("--seed", "-1"), 1, "seed must be a whole number"),
    Case(
        "workspace --threshold nan",
        workspace_with("--threshold", "nan"),
        1,
        "threshold must be a relative value",
    ),
    Case("workspace --voxel 1e-9", workspace_with("--voxel", "1e-9"), 1, "more than 4 GiB"),
    Case("workspace --workers 0", workspace_with("--workers", "0"), 1, "workers must be 1.."),
    Case(
        "workspace --workers 10000", workspace_with("--workers", "10000"), 1, "workers must be 1.."
    ),
    Case(
        "workspace --scheduler garbage",
        workspace_with("--scheduler", "garbage"),
        1,
        "scheduler must be a Dask address",
    ),
    Case(
        "workspace --scheduler http",
        workspace_with("--scheduler", "http://localhost:8786"),
        1,
        "scheduler must be a Dask address",
    ),
    Case("fk json is plain", fk("--json"), 0, check=valid_json),
    Case("fk outside the limits warns", fk("--q", "170 0"), 0, "outside the joint limits"),
]


def snapshot(folder: Path, skip: str | None) -> dict[str, str]:
    out = {}
    for path in folder.rglob("*"):
        relative = path.relative_to(folder)
        if skip and relative.parts[:1] == (skip,):
            continue
        if path.is_file() and not path.is_symlink():
            out[str(relative)] = hashlib.sha256(path.read_bytes()).hexdigest()
        else:
            out[str(relative)] = "folder" if path.is_dir() else "link"
    return out


def limits() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


@dataclass
class Outcome:
    work: Path
    before: dict[str, str]
    run: subprocess.CompletedProcess


def attack(case: Case, folder: Path) -> Outcome:
    """Build the case's inputs in ``folder`` and run its command in a limited subprocess."""
    work = folder / "work"
    work.mkdir()
    arguments = case.build(work)
    before = snapshot(work, case.output)
    environment = {**os.environ, "CAD2SIM_CACHE_DIR": str(folder / "cache"), "COLUMNS": "200"}
    environment.update(case.env or {})
    command = [sys.executable, "-m", "cad2sim", *arguments]
    try:
        run = subprocess.run(
            command,
            capture_output=True,
            text=True,
            errors="backslashreplace",
            timeout=case.seconds,
            preexec_fn=limits,
            env=environment,
            cwd=work,
        )
    except subprocess.TimeoutExpired:  # this case fails, the others still run and are judged
        said = f"the command ran past its budget of {case.seconds:g} s and was stopped"
        run = subprocess.CompletedProcess(command, -9, "", said)
    return Outcome(work, before, run)


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Outcome]:
    """Every case run once, as many at a time as there are cores (each is a process of its own)."""
    folders = {case.name: tmp_path_factory.mktemp("hostile") for case in CASES}
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        futures = {case.name: pool.submit(attack, case, folders[case.name]) for case in CASES}
        return {name: future.result() for name, future in futures.items()}


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_hostile_input(case: Case, outcomes: dict[str, Outcome]):
    outcome = outcomes[case.name]
    run = outcome.run
    output = run.stdout + run.stderr
    assert run.returncode == case.exit, output[-3000:]
    assert "Traceback" not in output and "internal error" not in output, output[-3000:]
    assert "\x1b" not in output and "\x07" not in output  # nothing a terminal would obey
    if case.says is not None:
        assert case.says in output, output[-3000:]
    assert snapshot(outcome.work, case.output) == outcome.before  # nothing else changed
    stray = [
        p.name
        for p in outcome.work.parent.rglob(".cad2sim-*")
        if p.name != ".cad2sim-manifest.json"
    ]
    assert not stray
    if case.check is not None:
        case.check(outcome.work, run.stdout)
