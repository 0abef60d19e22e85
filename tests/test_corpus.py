"""Public assemblies made by others (tests/data/corpus): drafted through the CLI, checked, and
their joints as the documents hold them (expected.yaml, read by independent scripts).

The default run takes a sample that covers each format and defect class seen in the corpus;
CAD2SIM_CORPUS=all runs every assembly (benchmarks/corpus.py prints the README's table)."""

from __future__ import annotations

import os

import pytest

from cad2sim.io.cad.occ import ocp_available
from corpus import CORPUS, assemblies, run

pytestmark = pytest.mark.skipif(not ocp_available(), reason="OpenCASCADE (cad2sim[cad]) missing")

SAMPLE = {
    # joints saved before FreeCAD 1.0 (Ondsel ES), 3 closed loops with 9 degrees of freedom
    "kwahoo2+freecad-motor-driver+delta-robot",
    # FreeCAD 1.1's joints (Suppressed), loops through hydraulic cylinders
    "FreeCAD+FreeCAD+excavator-1.1",
    # references rooted at components, through links to links in a third file
    "0x23+MicroManipulatorStepper+micromanipulator-v3",
    # SolidWorks STEP with its parts in other files and generated instance names
    "jess-moss+koch-v1-1+leader-arm",
}
CHOSEN = [a for a in assemblies() if os.environ.get("CAD2SIM_CORPUS") == "all" or a.name in SAMPLE]


def test_the_sample_is_in_the_corpus():
    assert {a.name for a in assemblies()} >= SAMPLE, sorted(p.name for p in CORPUS.iterdir())


@pytest.mark.parametrize("folder", CHOSEN, ids=[a.name for a in CHOSEN])
def test_a_real_assembly_drafts_and_checks_with_the_joints_it_holds(folder, tmp_path):
    outcome = run(folder, tmp_path, verify=False)
    assert outcome.steps == {"import": True, "check": True}, outcome.messages
    assert outcome.wrong == outcome.missing == 0, outcome
    assert outcome.jcs_gap < 1e-6  # mm: each joint frame on the CAD's JCS, computed apart
