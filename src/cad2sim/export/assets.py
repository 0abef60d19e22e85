"""Meshes and mass properties in each link's body frame, SI: the asset pipeline of every exporter.

Mass properties come from ``dynamics.yaml``, or from the link's mesh and a density (every closed
part of the mesh integrated by trimesh, combined with the parallel-axis theorem), or, for a link
with neither, a documented placeholder: ``TINY_MASS`` and ``TINY_INERTIA``, small enough not to
matter and large enough for every engine to accept, with a warning.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np
import trimesh

from cad2sim.errors import ExportError
from cad2sim.export.structure import Body
from cad2sim.model.mass import combine as combine_parts
from cad2sim.model.model import Model
from cad2sim.transforms import Array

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
    path = model.meshes[link]
    mesh = trimesh.load(path, force="mesh")
    mesh.apply_scale(model.units.to_m)
    return cast(trimesh.Trimesh, mesh)


def mesh_in_body(model: Model, link: int, T_world_body: Array) -> trimesh.Trimesh:
    """The link's mesh in its body frame, meters."""
    mesh = load_mesh(model, link)
    mesh.apply_transform(np.linalg.inv(T_world_body))
    return mesh


def mass_from_mesh(mesh: trimesh.Trimesh, density: float, label: str) -> LinkInertial:
    """Mass properties of a mesh of closed parts at ``density`` (kg/m^3), in the mesh's frame."""
    parts = mesh.split(only_watertight=False) if len(mesh.faces) else []
    open_parts = [p for p in parts if not p.is_watertight]
    if not parts or open_parts:
        raise ExportError(
            f"{label}: {len(open_parts)} of its {len(parts)} part(s) are not "
            f"closed, so it has no volume to compute mass from; close the mesh or "
            f"give mass, com and inertia in dynamics.yaml"
        )
    masses, coms, inertias = [], [], []
    for part in parts:
        if part.volume < 0:
            part.invert()  # inside-out normals
        masses.append(part.volume * density)
        coms.append(part.center_mass)
        inertias.append(part.moment_inertia * density)
    return combine(masses, coms, inertias)


def combine(masses: list[float], coms: list[Array], inertias: list[Array]) -> LinkInertial:
    """Mass properties of rigidly joined parts (each inertia about its own COM, same axes)."""
    return LinkInertial(*combine_parts(masses, coms, inertias))


def link_inertial(model: Model, link: int, T_world_body: Array) -> LinkInertial:
    """The link's mass properties in its body frame, from wherever the model has them."""
    R, p = T_world_body[:3, :3], T_world_body[:3, 3]
    name = model.link[link].name
    if link in model.inertials:
        inertial = model.inertials[link]
        return LinkInertial(inertial.mass, R.T @ (inertial.com - p), R.T @ inertial.inertia @ R)
    if link in model.densities:
        if link not in model.meshes:
            raise ExportError(
                f"dynamics.yaml: link {name}: a density needs a mesh, but meshes/ has none for it"
            )
        mesh = mesh_in_body(model, link, T_world_body)
        return mass_from_mesh(mesh, model.densities[link], f"meshes/{model.meshes[link].name}")
    return placeholder()  # the exporters warn about it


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
