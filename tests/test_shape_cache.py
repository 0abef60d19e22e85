"""The shape cache: outside the model folder, keyed by content, never following a planted link."""

from __future__ import annotations

import os

import cad2sim
from cad2sim.io.cad import shape_cache
from conftest import EXAMPLES


def test_a_planted_symlink_is_replaced_not_followed(tmp_path, monkeypatch):
    monkeypatch.setenv("CAD2SIM_CACHE_DIR", str(tmp_path / "cache"))
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    name = shape_cache.key("test", 1)
    entry = tmp_path / "cache" / "shapes" / name[:2] / f"{name}.json"
    entry.parent.mkdir(parents=True)
    entry.symlink_to(victim)
    assert shape_cache.cached_json(name, lambda: {"value": 3}) == {"value": 3}
    assert victim.read_text() == "precious"
    assert not entry.is_symlink() and entry.read_text() == '{"value": 3}'


def test_an_unwritable_cache_still_gives_results(tmp_path, monkeypatch):
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("x")
    monkeypatch.setenv("CAD2SIM_CACHE_DIR", str(blocker / "cache"))  # cannot be created
    assert shape_cache.cached_json(shape_cache.key("t", 2), lambda: [1, 2]) == [1, 2]
    mech = cad2sim.load(EXAMPLES / "scara")  # mesh checks go through the cache too
    assert len(mech.model.meshes) == 5


def test_a_changed_file_is_a_new_entry(tmp_path):
    path = tmp_path / "part.stl"
    path.write_bytes(b"one")
    first = shape_cache.file_digest(path)
    path.write_bytes(b"two!")
    os.utime(path, ns=(1, 1))
    assert shape_cache.file_digest(path) != first


def test_loading_a_cad_model_writes_nothing_into_its_folder(tmp_path, monkeypatch):
    import shutil

    from cad2sim.io.cad.occ import ocp_available

    if not ocp_available():
        import pytest

        pytest.skip("OpenCASCADE (cad2sim[cad]) not installed")
    model = tmp_path / "v4"
    shutil.copytree(EXAMPLES / "v4_engine", model)
    before = sorted(p.relative_to(model) for p in model.rglob("*"))
    monkeypatch.setenv("CAD2SIM_CACHE_DIR", str(tmp_path / "cache"))
    first = cad2sim.load(model)
    second = cad2sim.load(model)  # from the cache
    assert sorted(p.relative_to(model) for p in model.rglob("*")) == before
    assert first.model.meshes.keys() == second.model.meshes.keys()
    assert all(str(tmp_path / "cache") in str(p) for p in second.model.meshes.values())
