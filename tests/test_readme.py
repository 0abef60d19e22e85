"""The pasted outputs of README and the documentation pages stay true: every ``$ cad2sim ...``
block is run and compared.

Text is compared line by line (trailing spaces aside); the numbers of a ``verify`` table (errors
at round-off level, which move with the engines' versions) are compared as "below 1e-9".
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cad2sim.cli import app

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"```\n\$ (cad2sim [^\n]*)\n(.*?)```", re.S)
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
EXAMPLES = [block for page in PAGES for block in BLOCK.findall(page.read_text())]


def normalized(text: str, verify: bool) -> list[str]:
    lines = [line.rstrip() for line in text.strip().splitlines()]
    if verify:  # round-off errors: only that they are tiny
        lines = [re.sub(r"\b\d\.\d\de-1[0-9]\b", "<1e-9", line) for line in lines]
    return lines


def test_readme_has_output_examples():
    assert len(EXAMPLES) >= 6


@pytest.mark.parametrize(("command", "expected"), EXAMPLES, ids=[c for c, _ in EXAMPLES])
def test_readme_output_is_what_the_command_prints(command, expected, tmp_path, monkeypatch):
    for name in ("examples", "tests"):
        (tmp_path / name).symlink_to(ROOT / name)
    monkeypatch.chdir(tmp_path)  # paths as README shows them; outputs land in tmp_path
    result = CliRunner().invoke(app, shlex.split(command)[1:])
    verify = " verify " in f" {command} "
    assert normalized(result.output, verify) == normalized(expected, verify)
