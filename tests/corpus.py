"""The public assembly corpus (tests/data/corpus, made by others, with licences): each assembly
drafted with the CLI as a user would, checked, verified, and its joints compared with the
``expected.yaml`` read from its documents by independent scripts.  Used by tests/test_corpus.py
(a sample) and benchmarks/corpus.py (all of it, with the table the README shows)."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import yaml

CORPUS = Path(__file__).resolve().parent / "data" / "corpus"
# FreeCAD's lower pairs and what the drafts make of them
LOWER_PAIRS = {
    "Fixed": "fixed",
    "Revolute": "revolute",
    "Cylindrical": "cylindrical",
    "Slider": "prismatic",
    "Ball": "spherical",
}


@dataclass
class Outcome:
    """What a user gets from one assembly."""

    name: str
    kind: str
    steps: dict[str, bool] = field(default_factory=dict)  # import, check, verify -> passed
    right: int = 0  # the CAD's joints drafted with their type
    merged: int = 0  # drafted as one joint with others between the same parts (what all allow)
    wrong: int = 0  # drafted with another type
    missing: int = 0  # not drafted
    guesses: int = 0  # entries of the draft: section left to decide
    moving: int = 0  # coordinates of the draft
    jcs_checked: int = 0  # joint frames compared with the JCS computed from Document.xml here
    jcs_gap: float = 0.0  # the largest distance between the two (mm)
    messages: list[str] = field(default_factory=list)

    @property
    def usable(self) -> bool:
        """Imports, checks and verifies, with every joint of the CAD as the CAD has it (its type,
        its frames on the CAD's joint coordinate systems to 1e-6 mm where they were compared)."""
        complete = all(self.steps.values()) and len(self.steps) == 3
        return complete and not self.wrong + self.missing and self.jcs_gap < 1e-6


def assemblies() -> list[Path]:
    return sorted(p for p in CORPUS.iterdir() if (p / "expected.yaml").is_file())


def expected(folder: Path) -> dict:
    return yaml.safe_load((folder / "expected.yaml").read_text())


def run(folder: Path, work: Path, verify: bool = True, n: int = 20) -> Outcome:
    """Draft, check and verify one assembly through the CLI, into ``work``."""
    facts = expected(folder)
    kind = str(facts["kind"])[0]
    outcome = Outcome(folder.name, kind)
    main = next(folder.rglob(facts["main_file"]))
    draft = work / "draft"
    command = "import-step" if main.suffix.lower() in (".step", ".stp") else "import-freecad"
    steps = [("import", [command, str(main), "-o", str(draft)]), ("check", ["check", str(draft)])]
    if verify:
        steps.append(("verify", ["verify", str(draft), "--to", "urdf,mjcf", "--n", str(n)]))
    for step, arguments in steps:
        result = subprocess.run(
            [sys.executable, "-m", "cad2sim", *arguments], capture_output=True, text=True
        )
        outcome.steps[step] = result.returncode == 0
        if result.returncode != 0:
            outcome.messages.append(f"{step}: {(result.stdout + result.stderr).strip()[-600:]}")
            break
    if outcome.steps.get("import"):
        spec = yaml.safe_load((draft / "mechanism.yaml").read_text())
        _compare(outcome, facts, spec)
        if outcome.kind == "a" and main.suffix.lower() == ".fcstd":
            _compare_frames(outcome, main, spec, draft / "frames.csv")
    if outcome.steps.get("check"):
        import cad2sim

        outcome.moving = cad2sim.load(draft).dof
    return outcome


def _compare(outcome: Outcome, facts: dict, spec: dict) -> None:
    """The CAD's joints against the draft's: by name (the drafts keep FreeCAD's labels) and
    type, counted with repeats."""
    drafted = Counter(
        (str(body.get("name", "")), body["type"]) for body in (spec.get("joints") or {}).values()
    )
    outcome.guesses = len(spec.get("draft") or {})
    if outcome.kind != "a":
        return
    wanted = Counter(
        (_identifier(joint["label"]), LOWER_PAIRS[joint["type"]])
        for joint in facts["assemblies"][0].get("joints", [])
        if joint["type"] in LOWER_PAIRS and joint.get("activated") is not False
    )
    known = {name for name, _ in wanted}
    for name, kind in list(drafted):
        members = None if name in known else _split(name, known)
        if not members:
            continue
        del drafted[(name, kind)]  # "A_B": the CAD's joints A and B drafted as one
        for member in members:
            wanted[next(key for key in wanted if key[0] == member)] -= 1
            outcome.merged += 1
    names = Counter(name for name, _ in drafted.elements())
    for (name, kind), count in wanted.items():
        found = min(count, drafted[(name, kind)])
        outcome.right += found
        other = min(count - found, names[name] - drafted[(name, kind)])
        outcome.wrong += max(other, 0)
        outcome.missing += count - found - max(other, 0)


def _compare_frames(outcome: Outcome, main: Path, spec: dict, frames: Path) -> None:
    """Each drafted joint's frames against its JCSs computed here, independently of cad2sim's
    readers, from the document: world = assembly placement · part placement · PlacementN, for
    the joints whose references name a part of the assembly and an element (``Part.Face1``)."""
    root = ET.fromstring(zipfile.ZipFile(main).read("Document.xml"))
    props = {
        node.get("name"): {p.get("name"): p for p in node.iter("Property")}
        for node in root.find("ObjectData") or []
    }
    assembly = next(
        o.get("name") for o in root.iter("Object") if o.get("type") == "Assembly::AssemblyObject"
    )
    drafted = {}
    for line in frames.read_text().splitlines()[1:]:
        name, *values = line.split(",")
        drafted[name] = [float(v) for v in values[:3]]
    key = {body.get("name"): k for k, body in (spec.get("joints") or {}).items()}
    for name, p in props.items():
        if "JointType" not in p or ("Reference1" not in p and "Part1" not in p):
            continue
        label = _identifier(p["Label"].find("String").get("value", "")) if "Label" in p else name
        if label not in key:
            continue
        world = []
        for side in ("1", "2"):
            if "Reference1" not in p:  # before FreeCAD 1.0: the JCS is relative to Part1, a
                # link in the assembly placing the object it names
                part = p[f"Part{side}"].find("Link").get("value", "")
                pose = _multiply(
                    _multiply(_placement(props[assembly].get("Placement")),
                              _placement(props[part].get("Placement"))),
                    _placement(p.get(f"Placement{side}")),
                )  # fmt: skip
                world.append(pose[0])
                continue
            xlink = p[f"Reference{side}"].find("XLink")
            sub = xlink.find("Sub") if xlink is not None else None
            part, _, element = (sub.get("value", "") if sub is not None else "").partition(".")
            if xlink is None or "." in element or part not in props or not element:
                break
            pose = _multiply(
                _multiply(_placement(props[xlink.get("name")].get("Placement")),
                          _placement(props[part].get("Placement"))),
                _placement(p.get(f"Placement{side}")),
            )  # fmt: skip
            world.append(pose[0])
        if len(world) != 2:
            continue
        i, j = key[label].split("-")
        for k in (i, j):
            origin = drafted[f"F_{i}_{j}_{k}"]
            gap = min(math.dist(origin, w) for w in world)
            outcome.jcs_gap = max(outcome.jcs_gap, gap)
        outcome.jcs_checked += 1


def _placement(node: ET.Element | None) -> tuple[list[float], list[float]]:
    """(position mm, quaternion x, y, z, w) of a PropertyPlacement; identity when absent."""
    p = node.find("PropertyPlacement") if node is not None else None
    if p is None:
        return [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]
    return [float(p.get(k)) for k in ("Px", "Py", "Pz")], [
        float(p.get(k)) for k in ("Q0", "Q1", "Q2", "Q3")
    ]


def _multiply(a, b):
    """The placement a · b (quaternions x, y, z, w), written out by hand for independence."""
    (pa, (x, y, z, w)), (pb, q) = a, b

    def rotate(v):
        tx, ty, tz = 2 * (y * v[2] - z * v[1]), 2 * (z * v[0] - x * v[2]), 2 * (x * v[1] - y * v[0])
        return [
            v[0] + w * tx + y * tz - z * ty,
            v[1] + w * ty + z * tx - x * tz,
            v[2] + w * tz + x * ty - y * tx,
        ]

    position = [s + t for s, t in zip(pa, rotate(pb), strict=True)]
    X, Y, Z, W = q
    quaternion = [
        w * X + x * W + y * Z - z * Y,
        w * Y - x * Z + y * W + z * X,
        w * Z + x * Y - y * X + z * W,
        w * W - x * X - y * Y - z * Z,
    ]
    return position, quaternion  # fmt: skip


def _split(name: str, known: set[str]) -> list[str] | None:
    """``name`` as two or more known joint names joined by ``_`` (a merged joint), or None."""
    for k in range(1, len(name)):
        head, rest = name[:k], name[k + 1 :]
        if name[k] == "_" and head in known:
            if rest in known:
                return [head, rest]
            tail = _split(rest, known)
            if tail:
                return [head, *tail]
    return None


def _identifier(label: str) -> str:
    """A label as the drafts name a joint (cad2sim.io.cad_names.identifier, for short labels)."""
    return re.sub(r"[^A-Za-z0-9_]", "_", label).strip("_") or "part"


def table(outcomes: list[Outcome]) -> str:
    """The outcomes as the README shows them."""
    rows = [
        "| assembly | kind | import | check | verify | joints right / merged / wrong / missing | "
        "joint frames vs JCS [mm] | coordinates | guesses left | usable |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    mark = {True: "ok", False: "FAIL", None: "-"}
    for o in outcomes:
        joints = (
            f"{o.right} / {o.merged} / {o.wrong} / {o.missing}"
            if o.kind == "a"
            else "(none in the file)"
        )
        rows.append(
            f"| {o.name} | {o.kind} | {mark[o.steps.get('import')]} | "
            f"{mark[o.steps.get('check')]} | {mark[o.steps.get('verify')]} | {joints} | "
            f"{f'{o.jcs_gap:.1e} ({o.jcs_checked})' if o.jcs_checked else '-'} | "
            f"{o.moving} | {o.guesses} | {'yes' if o.usable else 'no'} |"
        )
    usable = sum(o.usable for o in outcomes)
    rows.append("")
    rows.append(f"usable without edits: {usable} of {len(outcomes)}")
    return "\n".join(rows)
