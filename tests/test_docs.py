"""The documentation site: ``mkdocs build --strict`` passes (no broken link, every API and CLI
reference generated), and the built pages render in headless Chromium — the index, an API
page, the search index, a link from the tutorial to the API reference."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from test_view import _browser

ROOT = Path(__file__).resolve().parents[1]
pytest.importorskip("mkdocs")
pytest.importorskip("mkdocstrings")


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    folder = tmp_path_factory.mktemp("site")
    run = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(folder)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={"NO_MKDOCS_2_WARNING": "1", "PATH": "/usr/bin:/bin"},
        timeout=600,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    return folder


def test_the_site_builds_strictly_with_the_references_generated(site):
    api = (site / "api.html").read_text()
    for name in ("inverse_dynamics", "import_urdf", "AssemblyError", "LoopSolver"):
        assert name in api, name
    cli = (site / "cli.html").read_text()
    for command in ("check", "torques", "workspace", "examples", "verify", "codegen"):
        assert f"cad2sim {command}" in cli, command
    index = json.loads((site / "search" / "search_index.json").read_text())
    assert any("two-frame" in doc["text"] for doc in index["docs"])


def test_the_pages_render_and_the_tutorial_links_to_the_api(site):
    browser = _browser()
    try:
        from selenium.webdriver.common.by import By

        browser.get((site / "index.html").as_uri())
        assert "cad2sim" in browser.title
        assert browser.find_element(By.TAG_NAME, "h1").text == "cad2sim"
        browser.get((site / "getting-started.html").as_uri())
        link = browser.find_element(By.LINK_TEXT, "the API reference")
        link.click()
        assert browser.current_url.endswith("/api.html")
        headings = [h.text for h in browser.find_elements(By.TAG_NAME, "h2")]
        assert "The mechanism" in " ".join(headings)
    finally:
        browser.quit()


def test_the_model_folder_reference_names_every_key_the_readers_accept():
    from cad2sim.io.dynamics import FIELDS
    from cad2sim.io.spec.parse import JOINT_FIELDS, SPEC_FIELDS
    from cad2sim.io.spec.sections import COUPLING_FIELDS, SUBSTRUCTURE_FIELDS

    page = (ROOT / "docs" / "model-folder.md").read_text()
    reference = page[page.index("## Every key") :]
    keys = {*SPEC_FIELDS, *JOINT_FIELDS, *SUBSTRUCTURE_FIELDS, *COUPLING_FIELDS, *FIELDS}
    from cad2sim.model.joints import JOINT_TYPES

    keys |= {"density", "position", "angle", "qw", "r11", *JOINT_TYPES}
    missing = sorted(
        key for key in keys if f"`{key}" not in reference and f"{key}," not in reference
    )
    assert not missing, missing


def test_the_public_api_has_a_docstring_everywhere_the_reference_shows():
    import inspect

    import cad2sim
    from cad2sim.mechanism import Mechanism

    missing = [
        name
        for name in cad2sim.__all__
        if name != "__version__" and not inspect.getdoc(getattr(cad2sim, name))
    ]
    missing += [
        f"Mechanism.{name}"
        for name, member in vars(Mechanism).items()
        if not name.startswith("_") and not inspect.getdoc(member)
    ]
    assert not missing, missing
