"""What every format of one export shares, built once: the structure (bodies, one-axis joints,
names), each body's mass properties and mesh (every mesh written once into ``meshes/``), and
the loops' follower equations (computed on first use, once, whichever formats ask)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

from cad2sim.export.assets import BodyAssets, body_assets
from cad2sim.export.fit import Follower, followers
from cad2sim.export.linear import linear_followers
from cad2sim.export.structure import Structure, build_structure
from cad2sim.model.model import Model

if TYPE_CHECKING:
    from cad2sim.mechanism import Mechanism


@dataclass
class ExportPlan:
    mech: Mechanism
    structure: Structure
    assets: dict[str, BodyAssets]  # body name -> its assets (mesh paths relative to the folder)
    warnings: list[str] = field(default_factory=list)  # said once, whatever the formats

    @property
    def model(self) -> Model:
        return self.mech.model

    @cached_property
    def linear(self) -> dict[str, tuple[str, float]]:
        """Passive variables that are exactly ``factor · input``: variable -> (input, factor)."""
        return linear_followers(self.mech)

    @cached_property
    def followers(self) -> tuple[dict[str, Follower], list[str]]:
        """Every single-input loop's passive variables as explicit functions, and what could not
        be expressed (see :mod:`cad2sim.export.fit`)."""
        return followers(self.mech, self.linear)


def build_plan(mech: Mechanism, folder: Path) -> ExportPlan:
    """The plan of an export into ``folder`` (its meshes are written there now)."""
    structure = build_structure(mech)
    warnings: list[str] = []
    assets = {b.name: body_assets(mech.model, b, folder, warnings) for b in structure.bodies}
    return ExportPlan(mech, structure, assets, list(dict.fromkeys(warnings)))
