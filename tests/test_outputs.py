"""Outputs are all-or-nothing and never destroy files cad2sim did not write."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

import cad2sim
import cad2sim.ground.staging as staging
from cad2sim.cli import app
from cad2sim.export import export
from cad2sim.ground.errors import ExportError
from conftest import EXAMPLES


def files(folder):
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())


def test_a_re_export_replaces_its_own_files_and_removes_stale_ones(tmp_path):
    out = tmp_path / "out"
    export(cad2sim.load(EXAMPLES / "scara"), "all", out)
    (out / "notes.txt").write_text("mine")  # the user's file beside the export
    (out / "meshes" / "old_link.stl").write_text("x")  # not in the manifest: the user's too
    export(cad2sim.load(EXAMPLES / "scara"), "urdf", out)
    written = files(out)
    assert "scara.urdf" in written and "scara.xml" not in written  # stale formats removed
    assert "notes.txt" in written and "meshes/old_link.stl" in written  # foreign files kept
    assert (out / "notes.txt").read_text() == "mine"


def test_files_cad2sim_did_not_write_are_not_overwritten_without_force(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "scara.urdf").write_text("the user's own URDF")
    with pytest.raises(ExportError, match=r"scara\.urdf exists and was not written by cad2sim"):
        export(cad2sim.load(EXAMPLES / "scara"), "all", out)
    assert (
        files(out) == ["scara.urdf"] and (out / "scara.urdf").read_text() == "the user's own URDF"
    )
    export(cad2sim.load(EXAMPLES / "scara"), "all", out, force=True)
    assert "<robot" in (out / "scara.urdf").read_text()


def test_an_export_into_the_model_folder_is_refused(example_copy):
    model = example_copy("scara")
    before = {p: p.read_bytes() for p in model.folder.rglob("*") if p.is_file()}
    result = CliRunner().invoke(app, ["export", str(model.folder), "-o", str(model.folder)])
    assert result.exit_code == 1 and "inside the model folder" in result.output
    result = CliRunner().invoke(app, ["export", str(model.folder), "-o", str(model.folder / "x")])
    assert result.exit_code == 1
    assert {p: p.read_bytes() for p in model.folder.rglob("*") if p.is_file()} == before


def test_a_folder_where_a_file_is_meant_is_an_error(tmp_path):
    out = tmp_path / "out"
    (out / "scara.urdf").mkdir(parents=True)
    with pytest.raises(ExportError, match=r"scara\.urdf is a folder where a file is meant"):
        export(cad2sim.load(EXAMPLES / "scara"), "urdf", out)


def test_a_failure_while_installing_puts_the_old_export_back(tmp_path, monkeypatch):
    out = tmp_path / "out"
    export(cad2sim.load(EXAMPLES / "scara"), "all", out)
    before = {p: (out / p).read_bytes() for p in files(out)}
    moves = []
    real = os.replace

    def failing(src, dst):
        moves.append(dst)
        if len(moves) == 12:  # old files moved aside, some new ones in: then it breaks
            raise OSError("disk full")
        return real(src, dst)

    monkeypatch.setattr(staging.os, "replace", failing)
    with pytest.raises(OSError, match="disk full"):
        export(cad2sim.load(EXAMPLES / "scara"), "urdf", out)
    monkeypatch.undo()
    assert {p: (out / p).read_bytes() for p in files(out)} == before
    assert not [p for p in tmp_path.rglob(".cad2sim-*") if p.name != staging.MANIFEST]


def test_sigterm_leaves_no_staging_folder(tmp_path):
    out = tmp_path / "out"
    command = [
        sys.executable,
        "-m",
        "cad2sim",
        "export",
        str(EXAMPLES / "v4_engine"),
        "-o",
        str(out),
    ]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while time.time() < deadline and not list(tmp_path.glob(".cad2sim-export-*")):
        time.sleep(0.01)  # wait until it is staging its files (its follower fits take a second)
    if process.poll() is not None:
        pytest.skip("the export finished before it could be stopped")
    process.send_signal(signal.SIGTERM)
    process.wait(timeout=60)
    assert process.returncode == 143
    assert not [p.name for p in tmp_path.iterdir()]  # no staging folder, no partial output


def test_import_freecad_never_overwrites_a_users_model(tmp_path):
    source = EXAMPLES.parent / "tests" / "data" / "freecad-assembly4" / "Asm4_Example1"
    out = tmp_path / "draft"
    out.mkdir()
    (out / "mechanism.yaml").write_text("# the user's own spec\n")
    result = CliRunner().invoke(
        app, ["import-freecad", str(source / "asm_tuto1.FCStd"), "-o", str(out)]
    )
    assert result.exit_code == 1 and "was not written by cad2sim" in result.output
    assert (out / "mechanism.yaml").read_text() == "# the user's own spec\n"
    assert files(out) == ["mechanism.yaml"]


@pytest.mark.parametrize("signature", ["0" * 64, "\u00e9", 7, None])
def test_a_manifest_cad2sim_did_not_sign_decides_nothing(tmp_path, signature):
    """A manifest that came with the folder (any signature but this user's key's, a non-ASCII
    one included) lists no file cad2sim may replace or remove."""
    import json

    (tmp_path / staging.MANIFEST).write_text(
        json.dumps({"written by": "cad2sim", "files": ["a.urdf"], "signature": signature})
    )
    assert staging._manifest(tmp_path) == {}
    (tmp_path / "a.urdf").write_text("<robot/>")
    staging._write_manifest(tmp_path, [Path("a.urdf")])
    assert list(staging._manifest(tmp_path)) == [Path("a.urdf")]  # what cad2sim signed itself


def test_a_file_cad2sim_wrote_and_the_user_changed_is_the_users(tmp_path):
    """Re-running into a folder replaces cad2sim's own files, not the ones edited since (nor
    removes them as stale): those need --force."""
    for content in ("a", "b"):
        with staging.staged(tmp_path, ".cad2sim-test-") as stage:
            (stage / "spec.yaml").write_text(content)
            (stage / "old.txt").write_text(content)
            staging.install(stage, tmp_path / "out")
    (tmp_path / "out" / "spec.yaml").write_text("the user's edit")
    (tmp_path / "out" / "old.txt").write_text("the user's edit too")
    with staging.staged(tmp_path, ".cad2sim-test-") as stage:
        (stage / "spec.yaml").write_text("c")
        with pytest.raises(ExportError, match=r"spec.yaml was changed since cad2sim wrote it"):
            staging.install(stage, tmp_path / "out")
    assert (tmp_path / "out" / "spec.yaml").read_text() == "the user's edit"
    with staging.staged(tmp_path, ".cad2sim-test-") as stage:
        (stage / "spec.yaml").write_text("c")
        staging.install(stage, tmp_path / "out", force=True)
    assert (tmp_path / "out" / "spec.yaml").read_text() == "c"
