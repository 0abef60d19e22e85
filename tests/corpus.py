"""The public assembly corpus (tests/data/corpus, made by others, with licences): each assembly
drafted with the CLI as a user would, checked, verified, and its joints compared with the
``expected.yaml`` read from its documents by independent scripts.  Used by tests/test_corpus.py
(a sample) and benchmarks/corpus.py (all of it, with the table the README shows)."""

from __future__ import annotations

import re
import subprocess
import sys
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
    messages: list[str] = field(default_factory=list)

    @property
    def usable(self) -> bool:
        """Imports, checks and verifies, with every joint of the CAD as the CAD has it."""
        return all(self.steps.values()) and len(self.steps) == 3 and not self.wrong + self.missing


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
        _compare(outcome, facts, yaml.safe_load((draft / "mechanism.yaml").read_text()))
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
        "coordinates | guesses left | usable |",
        "|---|---|---|---|---|---|---|---|---|",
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
            f"{o.moving} | {o.guesses} | {'yes' if o.usable else 'no'} |"
        )
    usable = sum(o.usable for o in outcomes)
    rows.append("")
    rows.append(f"usable without edits: {usable} of {len(outcomes)}")
    return "\n".join(rows)
