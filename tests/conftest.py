"""Shared test helpers: example folders, editable copies of them, tolerance helpers, golden
files."""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
DATA = Path(__file__).resolve().parent / "data"  # sample inputs made by others, with licences
EXAMPLE_NAMES = sorted(p.name for p in EXAMPLES.iterdir() if (p / "frames.csv").is_file())


def assert_poses_close(
    actual: np.ndarray, expected: np.ndarray, position: float = 1e-9, rotation: float = 1e-9
) -> None:
    """Poses (..., 4, 4) agree: translations within ``position`` m, rotations entrywise within
    ``rotation``."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    assert actual.shape == expected.shape
    np.testing.assert_allclose(actual[..., :3, 3], expected[..., :3, 3], rtol=0, atol=position)
    np.testing.assert_allclose(actual[..., :3, :3], expected[..., :3, :3], rtol=0, atol=rotation)
    np.testing.assert_array_equal(
        actual[..., 3, :], np.broadcast_to([0, 0, 0, 1], actual[..., 3, :].shape)
    )


NUMBER = re.compile(r"(?<![A-Za-z_\d.])-?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?(?![A-Za-z_\d])")


def assert_matches_golden(text: str, golden: Path | str) -> None:
    """``text`` is the golden file's, but for numbers, which agree to 1e-14 relative (some 50
    ULP: the last bits of sin, cos and fused multiply-adds differ between CPUs and libm
    builds, and a constant printed to 17 digits shows them).  After an intended change, write
    the goldens anew: CAD2SIM_UPDATE_GOLDEN=1 pytest -k golden."""
    golden = Path(golden)
    if os.environ.get("CAD2SIM_UPDATE_GOLDEN"):
        golden.write_text(text)
    expected = golden.read_text()
    if text == expected:
        return
    assert NUMBER.sub("#", text) == NUMBER.sub("#", expected), "the text differs, not a number"
    actual_numbers = [float(n) for n in NUMBER.findall(text)]
    golden_numbers = [float(n) for n in NUMBER.findall(expected)]
    np.testing.assert_allclose(actual_numbers, golden_numbers, rtol=1e-14, atol=1e-15)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


class EditableModel:
    """A copy of an example folder whose files a test can break."""

    def __init__(self, folder: Path):
        self.folder = folder

    def text(self, name: str) -> str:
        return (self.folder / name).read_text()

    def write(self, name: str, text: str) -> None:
        (self.folder / name).write_text(text)

    def replace(self, name: str, old: str, new: str, count: int = 1) -> None:
        text = self.text(name)
        assert old in text, f"{old!r} not in {name}"
        self.write(name, text.replace(old, new, count))


@pytest.fixture
def example_copy(tmp_path: Path):
    """``example_copy("planar_2r")`` -> an EditableModel in a temporary folder."""

    def make(name: str) -> EditableModel:
        target = tmp_path / name
        shutil.copytree(EXAMPLES / name, target)
        return EditableModel(target)

    return make


@pytest.fixture(autouse=True, scope="session")
def private_shape_cache(tmp_path_factory: pytest.TempPathFactory):
    """Tests use a cache of their own, never the user's (and start it empty), and the numpy
    kinematics unless a test asks for the compiled kernel (tests/test_kernel.py), so that no
    result depends on which kernels an earlier test left in the cache."""
    folder = tmp_path_factory.mktemp("shape-cache")
    patch = pytest.MonkeyPatch()
    patch.setenv("CAD2SIM_CACHE_DIR", str(folder))
    patch.setenv("CAD2SIM_KERNEL", "numpy")
    yield folder
    patch.undo()
