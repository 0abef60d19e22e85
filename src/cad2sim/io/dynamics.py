"""Read ``dynamics.yaml``: per link either mass, COM and inertia (the model's units, CAD axes), or
a ``density`` (always kg/m^3, as material tables give it) from which the exporters compute the
mass properties of the link's closed mesh."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from cad2sim.ground.errors import Problem
from cad2sim.ground.text import shown
from cad2sim.ground.transforms import Array
from cad2sim.ground.units import Units
from cad2sim.io.spec.yaml_file import read_yaml
from cad2sim.io.values import Reporter
from cad2sim.model.model import Inertial, Link, frozen

FIELDS = ("mass", "com", "inertia")


def read_dynamics(
    path: Path, label: str, units: Units, links: tuple[Link, ...]
) -> tuple[dict[int, Inertial], dict[int, float], list[Problem]]:
    """Parse per-link mass properties or densities; links may be keyed by number or by name."""
    raw, problems = read_yaml(path, label)
    if problems:
        return {}, {}, problems
    return parse_dynamics(raw, label, units, links)


def parse_dynamics(
    raw: object, label: str, units: Units, links: tuple[Link, ...]
) -> tuple[dict[int, Inertial], dict[int, float], list[Problem]]:
    """:func:`read_dynamics` on a mapping already in memory (as dynamics.yaml holds it)."""
    r = Reporter(label)
    if not isinstance(raw, Mapping):
        r.add("", "expected a mapping of link -> {mass, com, inertia} or {density}")
        return {}, {}, r.problems
    densities: dict[int, float] = {}
    by_name = {link.name: link.index for link in links}
    numbers = set(by_name.values())
    out: dict[int, Inertial] = {}
    for key, body in raw.items():
        index = by_name.get(key, key if key in numbers else None)
        if index is None or isinstance(key, bool):
            known = ", ".join(f"{link.index} ({link.name})" for link in links)
            r.add(f"link {key}", f"is not a link of the spec; links are {known}")
            continue
        if index in out or index in densities:
            r.add(f"link {key}", "is given twice (by number and by name)")
            continue
        if isinstance(body, Mapping) and "density" in body:
            density = _density(body, r, f"link {key}")
            if density is not None:
                densities[index] = density
            continue
        inertial = _inertial(body, units, r, f"link {key}")
        if inertial is not None:
            out[index] = inertial
    return out, densities, r.problems


def _density(body: Mapping, r: Reporter, where: str) -> float | None:
    extra = [k for k in body if k != "density"]
    if extra:
        r.add(
            where, f"give either density or mass/com/inertia, not both (found {', '.join(extra)})"
        )
        return None
    density = r.number(body["density"], where, "density (kg/m^3)")
    if density is not None and density <= 0:
        r.add(where, f"density must be positive, found {density:g} kg/m^3")
        return None
    return density


def _inertial(body: object, units: Units, r: Reporter, where: str) -> Inertial | None:
    if not isinstance(body, Mapping):
        r.add(where, f"expected {{mass, com, inertia}}, found {shown(body)}")
        return None
    r.unknown_keys(dict(body), FIELDS, where)
    missing = [f for f in FIELDS if f not in body]
    if missing:
        r.add(where, f"missing {', '.join(missing)}")
        return None
    mass = r.number(body["mass"], where, "mass")
    com = r.vector(body["com"], 3, where, "com")
    inertia = r.vector(body["inertia"], 6, where, "inertia [ixx, iyy, izz, ixy, ixz, iyz]")
    if mass is None or com is None or inertia is None:
        return None
    ixx, iyy, izz, ixy, ixz, iyz = inertia
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    mass_unit = f"{units.mass}*{units.length}^2"
    if mass <= 0:
        r.add(where, f"mass must be positive, found {mass:g} {units.mass}")
    problem = inertia_problem(tensor, mass_unit)
    if problem:
        r.add(where, problem)
    length = units.to_m
    return Inertial(
        mass=mass * units.to_kg,
        com=frozen(np.array(com) * length),
        inertia=frozen(tensor * units.to_kg * length**2),
    )


def inertia_problem(tensor: Array, unit: str) -> str | None:
    """Why a (3, 3) inertia about the COM is no rigid body's (not positive definite, or its
    principal moments break the triangle inequality), or None."""
    principal = np.linalg.eigvalsh(tensor)
    scale = max(float(np.abs(principal).max()), 1e-300)
    if principal.min() <= 1e-12 * scale:
        return (
            f"inertia must be positive definite; principal moments are "
            f"{', '.join(f'{p:.6g}' for p in principal)} {unit}"
        )
    a, b, c = principal
    if a + b < c * (1 - 1e-9):
        return (
            f"principal moments {a:.6g}, {b:.6g}, {c:.6g} {unit} violate the "
            f"triangle inequality ({a:.6g} + {b:.6g} < {c:.6g}); no rigid body has them"
        )
    return None
