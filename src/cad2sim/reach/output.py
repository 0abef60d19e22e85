"""What a workspace run writes: the maps (``workspace.npz``), their projections on the three
planes (``projections.png``), the reached voxels in 3-D (``points.png``) and an interactive page
to turn them (``workspace.html``, self-contained plotly, where plotly is installed).  Lengths
in the pictures in the model's units."""

from __future__ import annotations

import importlib.util
import math
import textwrap
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no screen needed

import matplotlib.pyplot as plt
import numpy as np

from cad2sim.ground.staging import check_output, install, staged
from cad2sim.ground.transforms import Array
from cad2sim.ground.units import Units
from cad2sim.reach.result import Workspace

MAX_POINTS = 30_000  # voxels drawn in the 3-D picture: every k-th beyond this
PAGE_POINTS = 40_000  # voxels on the interactive page


def shown_maps(result: Workspace) -> dict[str, tuple[Array, str, str]]:
    """name -> (grid, label, "max" or "min": what a projection keeps) of the maps worth
    drawing, NaN where nothing was reached."""
    reached = result.count > 0
    maps: dict[str, tuple[Array, str, str]] = {}
    if result.reachability.max(initial=0) > 1.5 / result.settings.orientations:
        maps["reachability"] = (  # not where the frame keeps one approach direction (planar)
            np.where(reached, result.reachability, np.nan),
            "reachability index (share of approach directions)",
            "max",
        )
    maps |= {
        "manipulability": (
            result.manipulability,
            f"best manipulability (m^{result.settings.rank})",
            "max",
        ),
        "inverse_condition": (result.inverse_condition, "best inverse condition number", "max"),
    }
    if np.nanmin(result.constraint_conditioning, initial=1.0) < 1.0:  # a mechanism with loops
        maps["constraint_conditioning"] = (
            result.constraint_conditioning,
            "loop constraint conditioning, worst (0: singular)",
            "min",
        )
    return maps


def projections(result: Workspace, units: Units, file: Path) -> Path:
    """Each map's maximum (or minimum) along z, y and x: one row per map, a column per plane;
    a plane seen edge-on (a planar mechanism's side views) is left out."""
    maps = shown_maps(result)
    scale = 1 / units.to_m
    edges = [
        result.origin[k] + np.arange(result.count.shape[k] + 1) * result.voxel for k in range(3)
    ]
    planes = [
        plane
        for plane in [(0, 1, 2, "top (x, y)"), (0, 2, 1, "front (x, z)"), (1, 2, 0, "side (y, z)")]
        if min(result.count.shape[plane[0]], result.count.shape[plane[1]]) > 1
    ] or [(0, 1, 2, "top (x, y)")]
    flat = len(planes) == 1  # one view: the maps side by side
    rows, columns = (1, len(maps)) if flat else (len(maps), len(planes))
    figure, grid_axes = plt.subplots(
        rows,
        columns,
        figsize=(4.6 * columns + 1.0, 4.0 * rows + 0.6),
        squeeze=False,
        layout="constrained",
    )
    axes = grid_axes.T if flat else grid_axes  # axes[map][plane]
    names = "xyz"
    for row, (grid, label, keep) in enumerate(maps.values()):
        finite = grid[np.isfinite(grid)]
        # a few samples near a singularity must not wash out the rest of the scale
        top = float(np.percentile(finite, 99.5)) if finite.size else 1.0
        for column, (a, b, along, title) in enumerate(planes):
            axis = axes[row, column]
            with warnings.catch_warnings():  # columns nothing reached: NaN, drawn blank
                warnings.simplefilter("ignore", RuntimeWarning)
                image = (
                    (np.nanmax if keep == "max" else np.nanmin)(grid, axis=along)
                    if finite.size
                    else np.zeros((grid.shape[a], grid.shape[b]))
                )
            if a > b:
                image = image.T
            mesh = axis.pcolormesh(
                edges[a] * scale,
                edges[b] * scale,
                image.T,
                cmap="viridis",
                vmin=0,
                vmax=top or 1.0,
                shading="flat",
            )
            axis.set_aspect("equal")
            axis.set_xlabel(f"{names[a]} [{units.length}]")
            axis.set_ylabel(f"{names[b]} [{units.length}]")
            axis.set_title(f"{title}", fontsize=9)
        figure.colorbar(mesh, ax=list(axes[row]), shrink=0.85, label=label)
    figure.suptitle(textwrap.fill(_title(result, units), 30 * columns), fontsize=10)
    figure.savefig(file, dpi=110)
    plt.close(figure)
    return file


def points(result: Workspace, units: Units, file: Path) -> Path:
    """The reached voxels' centres in 3-D, coloured by the first map worth drawing (the
    reachability index where there is one), cut open at the middle of y so the inside shows."""
    centres, index = result.centers()
    if len(centres):
        middle = (centres[:, 1].min() + centres[:, 1].max()) / 2
        keep = centres[:, 1] <= middle
        centres, index = centres[keep], index[keep]
    step = max(1, len(centres) // MAX_POINTS)
    centres, index = centres[::step] / units.to_m, index[::step]
    grid, label, _ = next(iter(shown_maps(result).values()))
    values = grid[tuple(index.T)]
    figure = plt.figure(figsize=(8, 7))
    axis = figure.add_subplot(projection="3d")
    cloud = axis.scatter(*centres.T, c=values, s=3, cmap="viridis", vmin=0, depthshade=False)
    axis.set_xlabel(f"x [{units.length}]")
    axis.set_ylabel(f"y [{units.length}]")
    axis.set_zlabel(f"z [{units.length}]")
    axis.set_box_aspect(np.ptp(centres, axis=0) + 1e-9 if len(centres) else (1, 1, 1))
    figure.colorbar(cloud, ax=axis, shrink=0.7, label=label)
    shown = "the half y <= its middle" + (f", every {step}th voxel" if step > 1 else "")
    axis.set_title(_title(result, units).replace("; ", ";\n", 1) + f"\n{shown}", fontsize=9)
    figure.savefig(file, dpi=110)
    plt.close(figure)
    return file


def page(result: Workspace, units: Units, file: Path) -> Path | None:
    """An interactive 3-D page of the reached voxels, one button per map; None without
    plotly (``pip install plotly``)."""
    if importlib.util.find_spec("plotly") is None:
        return None
    import plotly.graph_objects as go

    centres, index = result.centers()
    step = max(1, math.ceil(len(centres) / PAGE_POINTS))
    index = index[::step]
    centres = (centres[::step] / units.to_m).astype(np.float32)  # a page of a few MB
    maps = shown_maps(result)
    traces = []
    for name, (grid, _, _) in maps.items():
        values = np.nan_to_num(grid[tuple(index.T)]).astype(np.float32)
        traces.append(
            go.Scatter3d(
                x=centres[:, 0],
                y=centres[:, 1],
                z=centres[:, 2],
                mode="markers",
                name=name,
                visible=name == next(iter(maps)),
                marker={
                    "size": 2,
                    "color": values,
                    "colorscale": "Viridis",
                    "colorbar": {"title": name.replace("_", " ")},
                },
                hovertemplate=(
                    f"x %{{x:.4g}} y %{{y:.4g}} z %{{z:.4g}} {units.length}<br>"
                    f"{name} %{{marker.color:.4g}}<extra></extra>"
                ),
            )
        )
    buttons = [
        {
            "label": name,
            "method": "update",
            "args": [{"visible": [k == n for k in range(len(maps))]}],
        }
        for n, name in enumerate(maps)
    ]
    layout = go.Layout(
        title=_title(result, units),
        scene={
            "aspectmode": "data",
            **{f"{a}axis": {"title": f"{a} [{units.length}]"} for a in "xyz"},
        },
        updatemenus=[{"buttons": buttons, "direction": "down", "x": 0.0, "y": 1.08}],
    )
    go.Figure(traces, layout).write_html(file, include_plotlyjs=True, full_html=True)
    return file


def _title(result: Workspace, units: Units) -> str:
    """What the run was, in one line."""
    s = result.settings
    return (
        f"{result.model}: {s.frame}, {s.samples:,} samples (seed {s.seed}), voxel "
        f"{s.voxel / units.to_m:g} {units.length}, {s.orientations} direction bins; "
        f"{result.reached:,} voxels reached"
    )


def write_workspace(
    result: Workspace, units: Units, folder: Path, model_folder: Path | None, force: bool = False
) -> list[Path]:
    """Every file of the run into ``folder``, whole or not at all; returns them."""
    folder = Path(folder)
    check_output(folder, model_folder)
    with staged(folder.parent, ".cad2sim-workspace-") as staging:
        result.save(staging / "workspace.npz")
        projections(result, units, staging / "projections.png")
        points(result, units, staging / "points.png")
        page(result, units, staging / "workspace.html")
        return install(staging, folder, force)
