"""Meshes and mass properties in each link's body frame, SI: the asset pipeline of every exporter.

Mass properties are the model's (``dynamics.yaml``, or integrated from the link's mesh or CAD
solids and a density when the model was read), or, for a link without, a documented
placeholder: ``TINY_MASS`` and ``TINY_INERTIA``, small enough not to matter and large enough
for every engine to accept, with a warning.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np

from cad2sim.export.structure import Body
from cad2sim.ground.transforms import Array
from cad2sim.model.model import Model

if TYPE_CHECKING:
    import trimesh

TINY_MASS = 1e-6  # kg, for links without dynamics
TINY_INERTIA = 1e-12  # kg m^2 (principal moments of that placeholder)


@dataclass(frozen=True)
class LinkInertial:
    """Mass properties in a body frame: mass (kg), COM (m) and inertia about the COM (kg m^2)."""

    mass: float
    com: Array
    inertia: Array
    placeholder: bool = False  # the link had no dynamics: TINY_MASS / TINY_INERTIA


def placeholder() -> LinkInertial:
    return LinkInertial(TINY_MASS, np.zeros(3), np.eye(3) * TINY_INERTIA, placeholder=True)


def load_mesh(model: Model, link: int) -> trimesh.Trimesh:
    """The link's mesh in meters, CAD (world) coordinates at the zero configuration."""
    import trimesh

    path = model.meshes[link]
    mesh = trimesh.load(path, force="mesh")
    mesh.apply_scale(model.units.to_m)
    return cast(trimesh.Trimesh, mesh)


def mesh_in_body(model: Model, link: int, T_world_body: Array) -> trimesh.Trimesh:
    """The link's mesh in its body frame, meters."""
    mesh = load_mesh(model, link)
    mesh.apply_transform(np.linalg.inv(T_world_body))
    return mesh


def link_inertial(model: Model, link: int, T_world_body: Array) -> LinkInertial:
    """The link's mass properties in its body frame (a placeholder where it has none)."""
    if link not in model.inertials:
        return placeholder()  # the exporters warn about it
    R, p = T_world_body[:3, :3], T_world_body[:3, 3]
    inertial = model.inertials[link]
    return LinkInertial(inertial.mass, R.T @ (inertial.com - p), R.T @ inertial.inertia @ R)


def write_mesh(model: Model, link: int, T_world_body: Array, folder: Path) -> Path:
    """Write the link's mesh in its body frame, in meters, as ``folder/<link>.stl``."""
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / f"{model.link[link].name}.stl"
    mesh_in_body(model, link, T_world_body).export(target)
    return target


@dataclass(frozen=True)
class BodyAssets:
    """What an exporter writes for one body: its mass properties and its mesh file (relative to
    the exported file), if it has one."""

    inertial: LinkInertial
    mesh: str | None


def body_assets(model: Model, body: Body, folder: Path, warnings: list[str]) -> BodyAssets:
    """Mass properties and mesh of an export body, warning about links without dynamics; the
    massless bodies inside multi-axis joints get the placeholder."""
    if body.link is None:
        return BodyAssets(placeholder(), None)
    inertial = link_inertial(model, body.link, body.T_world_body)
    if inertial.placeholder:
        warnings.append(f"link {body.name} has no dynamics: placeholder mass written")
    if body.link not in model.meshes:
        return BodyAssets(inertial, None)
    path = write_mesh(model, body.link, body.T_world_body, folder / "meshes")
    return BodyAssets(inertial, f"meshes/{path.name}")
