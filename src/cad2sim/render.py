"""Pictures of a mechanism at a configuration: links as their meshes (or as lines between their
joint anchors), frames as RGB triads.  Used by ``cad2sim show`` and the LaTeX report."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import cast

import matplotlib

matplotlib.use("Agg")  # files only, no screen needed

import matplotlib.pyplot as plt
import numpy as np
from mpl_toolkits.mplot3d import Axes3D
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

from cad2sim.mechanism import Mechanism
from cad2sim.transforms import Array, invert

MAX_FACES = 3000  # per link: enough to recognise a part, light enough for a PDF figure
COLORS = plt.get_cmap("tab10")


def link_motions(mech: Mechanism, q: Array) -> dict[int, Array]:
    """Each link's displacement from its CAD pose, M_j(q) = P_{E_j}(q) · P_{E_j}(0)^-1."""
    model = mech.model
    entering = {j: model.joint[key].frame(j) for j, key in model.parent.items()}
    poses = mech.fk(q, frames=list(entering.values()))
    motions = {1: np.eye(4)}
    for link, name in entering.items():
        motions[link] = poses[name] @ invert(model.frame[name].pose)
    return motions


def draw(mech: Mechanism, q: Array, ax: Axes3D, title: str | None = None) -> None:
    """Draw the mechanism at coordinates ``q`` (SI) into a 3D axes, in the model's length unit."""
    model = mech.model
    scale = 1.0 / model.units.to_m
    motions = link_motions(mech, q)
    points = []
    for n, link in enumerate(model.links):
        color = COLORS(n % 10)
        M = motions[link.index]
        if link.index in model.meshes:
            import trimesh

            mesh = cast(trimesh.Trimesh, trimesh.load(model.meshes[link.index], force="mesh"))
            faces = mesh.faces
            if len(faces) > MAX_FACES:
                faces = faces[np.linspace(0, len(faces) - 1, MAX_FACES).astype(int)]
            vertices = (mesh.vertices * model.units.to_m) @ M[:3, :3].T + M[:3, 3]
            triangles = vertices[faces] * scale
            ax.add_collection3d(
                Poly3DCollection(triangles, facecolor=color, edgecolor="none", alpha=0.35)
            )
            points.append(triangles.reshape(-1, 3))
        anchors = [(M @ f.pose)[:3, 3] * scale for f in model.frames if f.link == link.index]
        if len(anchors) > 1:
            a = np.array(anchors)
            ax.plot(a[:, 0], a[:, 1], a[:, 2], color=color, linewidth=2.5)
        points.append(np.array(anchors).reshape(-1, 3))
    cloud = np.concatenate([p for p in points if len(p)])
    size = float(np.ptp(cloud, axis=0).max()) or 1.0
    poses = mech.fk(q)
    segments, colors = [], []
    for frame in model.frames:
        T = poses[frame.name]
        length = size * (0.08 if frame.name.count("_") == 3 else 0.12)
        for k, c in enumerate("rgb"):
            start = T[:3, 3] * scale
            segments.append([start, start + T[:3, k] * length])
            colors.append(c)
    ax.add_collection3d(Line3DCollection(segments, colors=colors, linewidths=1.2))
    center = (cloud.max(axis=0) + cloud.min(axis=0)) / 2
    for axis, c in zip("xyz", center, strict=True):
        getattr(ax, f"set_{axis}lim")(c - size / 2, c + size / 2)
        getattr(ax, f"set_{axis}label")(f"{axis} [{model.units.length}]")
    ax.set_box_aspect((1, 1, 1))  # type: ignore[arg-type]  # a 3D axes takes three
    if title:
        ax.set_title(title, fontsize=9)


def configuration_text(mech: Mechanism, q: Array) -> str:
    """``q_1_2 = 30 deg, ...`` in the model's units."""
    units = mech.model.units
    return ", ".join(
        f"{v.name} = {value / units.factor(v.quantity):.4g} {units.symbol(v.quantity)}"
        for v, value in zip(mech.model.coordinates, q, strict=True)
    )


def picture(
    mech: Mechanism,
    configurations: Sequence[Array],
    path: Path,
    size: tuple[float, float] = (6.4, 4.8),
    dpi: int = 120,
) -> Path:
    """Save a figure with one view per configuration (PNG or PDF, by the file's suffix)."""
    figure = plt.figure(figsize=(size[0] * len(configurations), size[1]), dpi=dpi)
    for n, q in enumerate(configurations):
        ax = figure.add_subplot(1, len(configurations), n + 1, projection="3d")
        draw(mech, np.asarray(q, dtype=float), ax, configuration_text(mech, q))
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path)
    plt.close(figure)
    return path
