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
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator
from mpl_toolkits.mplot3d import Axes3D
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

from cad2sim.display import value_text, zero_of
from cad2sim.ground.transforms import Array, invert
from cad2sim.mechanism import Mechanism
from cad2sim.model.graph import entering_frame

TITLE_WIDTH = 100  # characters of a picture's title line

MAX_FACES = 3000  # per link: enough to recognise a part, light enough for a PDF figure
COLORS = plt.get_cmap("tab10")


def link_motions(mech: Mechanism, q: Array) -> dict[int, Array]:
    """Each link's displacement from its CAD pose, M_j(q) = P_{E_j}(q) · P_{E_j}(0)^-1."""
    model = mech.model
    entering = {link.index: entering_frame(model, link.index) for link in model.links}
    poses = mech.fk(q, frames=[name for name in entering.values() if name])
    return {
        link: np.eye(4) if name is None else poses[name] @ invert(model.frame[name].pose)
        for link, name in entering.items()
    }


def draw(mech: Mechanism, q: Array, ax: Axes3D, title: str | None = None) -> None:
    """Draw the mechanism at coordinates ``q`` (SI) into a 3D axes, in the model's length unit.

    Meshes are translucent, large ones more so (a housing must not hide what moves inside it);
    the lines between each link's frames and the frame triads are drawn over every mesh, and a
    legend names the links by their colour.
    """
    model = mech.model
    scale = 1.0 / model.units.to_m
    motions = link_motions(mech, q)
    ax.computed_zorder = False  # meshes below, skeleton and frames above, whatever the depth
    meshes = {
        link.index: _mesh_triangles(mech, link.index, motions[link.index]) for link in model.links
    }
    extents = {
        i: float(np.ptp(t.reshape(-1, 3), axis=0).max()) for i, t in meshes.items() if t is not None
    }
    typical = float(np.median(list(extents.values()))) if extents else 1.0
    points, handles = [], []
    for n, link in enumerate(model.links):
        color = COLORS(n % 10)
        M = motions[link.index]
        triangles = meshes[link.index]
        if triangles is not None:
            alpha = float(np.clip(0.4 * typical / max(extents[link.index], 1e-12), 0.08, 0.4))
            ax.add_collection3d(
                Poly3DCollection(
                    triangles, facecolor=color, edgecolor="none", alpha=alpha, zorder=1
                )
            )
            points.append(triangles.reshape(-1, 3))
        anchors = [(M @ f.pose)[:3, 3] * scale for f in model.frames if f.link == link.index]
        if len(anchors) > 1:
            a = np.array(anchors)
            ax.plot(a[:, 0], a[:, 1], a[:, 2], color=color, linewidth=2.5, zorder=3)
        points.append(np.array(anchors).reshape(-1, 3))
        handles.append(Patch(color=color, label=f"{link.index} {link.name}"))
    cloud = np.concatenate([p for p in points if len(p)])
    size = float(np.ptp(cloud, axis=0).max()) or 1.0
    poses = mech.fk(q)
    segments, colors = [], []
    for frame in model.frames:
        T = poses[frame.name]
        length = size * (0.06 if frame.name.count("_") == 3 else 0.1)
        for k, c in enumerate("rgb"):
            start = T[:3, 3] * scale
            segments.append([start, start + T[:3, k] * length])
            colors.append(c)
    ax.add_collection3d(Line3DCollection(segments, colors=colors, linewidths=1.0, zorder=4))
    center = (cloud.max(axis=0) + cloud.min(axis=0)) / 2
    for axis, c in zip("xyz", center, strict=True):
        getattr(ax, f"set_{axis}lim")(c - size / 2, c + size / 2)
        getattr(ax, f"set_{axis}label")(f"{axis} [{model.units.length}]", fontsize=8, labelpad=6)
        getattr(ax, f"{axis}axis").set_major_locator(MaxNLocator(4))
    ax.tick_params(labelsize=7, pad=1)
    ax.set_box_aspect((1, 1, 1))  # type: ignore[arg-type]  # a 3D axes takes three
    ax.legend(
        handles=handles,
        loc="upper left",
        bbox_to_anchor=(1.15, 1.0),
        fontsize=7,
        frameon=False,
        title="links",
        title_fontsize=8,
    )
    if title:  # a humanoid's 21 coordinates in lines, not one line wider than the figure
        ax.set_title(_wrapped(title), fontsize=9)


def _wrapped(title: str) -> str:
    """A title of ``a = 1 deg, b = 2 mm, ...`` in lines of at most TITLE_WIDTH characters,
    broken between the values, never inside one."""
    lines: list[str] = []
    for item in title.split(", "):
        if lines and len(lines[-1]) + 2 + len(item) <= TITLE_WIDTH:
            lines[-1] += ", " + item
        else:
            lines.append(item)
    return ",\n".join(lines)


def _mesh_triangles(mech: Mechanism, link: int, M: Array) -> Array | None:
    """The link's mesh moved by M, as (faces, 3, 3) in the model's length unit (decimated)."""
    model = mech.model
    if link not in model.meshes:
        return None
    import trimesh

    mesh = cast(trimesh.Trimesh, trimesh.load(model.meshes[link], force="mesh"))
    faces = mesh.faces
    if len(faces) > MAX_FACES:
        faces = faces[np.linspace(0, len(faces) - 1, MAX_FACES).astype(int)]
    vertices = (mesh.vertices * model.units.to_m) @ M[:3, :3].T + M[:3, 3]
    return vertices[faces] / model.units.to_m


def configuration_text(mech: Mechanism, q: Array) -> str:
    """``q_1_2 = 30 deg, ...`` in the model's units."""
    units = mech.model.units
    return ", ".join(
        f"{v.name} = "
        f"{value_text(value / units.factor(v.quantity), zero_of(mech.model, v.quantity))} "
        f"{units.symbol(v.quantity)}"
        for v, value in zip(mech.model.coordinates, q, strict=True)
    )


def picture(
    mech: Mechanism,
    configurations: Sequence[Array],
    path: Path,
    size: tuple[float, float] = (7.5, 5.4),
    dpi: int = 120,
) -> Path:
    """Save a figure with one view per configuration (PNG or PDF, by the file's suffix)."""
    figure = plt.figure(figsize=(size[0] * len(configurations), size[1]), dpi=dpi)
    for n, q in enumerate(configurations):
        ax = figure.add_subplot(1, len(configurations), n + 1, projection="3d")
        draw(mech, np.asarray(q, dtype=float), ax, configuration_text(mech, q))
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, bbox_inches="tight")  # keeps the legend beside the axes
    plt.close(figure)
    return path
