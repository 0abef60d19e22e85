"""What a workspace run writes: the maps (``workspace.npz``), their projections on the three
planes (``projections.png``), the reached voxels in 3-D (``points.png``) and an interactive page
to turn them (``workspace.html``, self-contained plotly, where plotly is installed).  Lengths
in the pictures in the model's units."""

from __future__ import annotations

import importlib.util
import math
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no screen needed

import matplotlib.pyplot as plt
import numpy as np

from cad2sim.reach.result import Workspace
from cad2sim.staging import check_output, install, staged
from cad2sim.transforms import Array
from cad2sim.units import Units

MAX_POINTS = 30_000  # voxels drawn in the 3-D picture: every k-th beyond this
PAGE_POINTS = 40_000  # voxels on the interactive page


def shown_maps(result: Workspace) -> dict[str, tuple[Array, str]]:
    """name -> (grid, label) of the maps worth drawing (NaN where nothing was reached)."""
    maps: dict[str, tuple[Array, str]] = {
        "reachability": (
            np.where(result.count > 0, result.reachability, np.nan),
            "reachability index (share of approach directions)",
        ),
        "manipulability": (
            result.manipulability,
            f"best manipulability (m^{result.settings.rank})",
        ),
        "inverse_condition": (result.inverse_condition, "best inverse condition number"),
    }
    if result.constraint_singular.any() or result.io_singular.any():
        singular = (result.constraint_singular + result.io_singular).astype(float)
        maps["singular"] = (
            np.where(result.count > 0, singular / np.maximum(result.count, 1), np.nan),
            "share of samples near a singularity",
        )
    return maps


def projections(result: Workspace, units: Units, file: Path) -> Path:
    """Each map's maximum along z, y and x: one row per map, three planes."""
    maps = shown_maps(result)
    scale = 1 / units.to_m
    figure, axes = plt.subplots(
        len(maps), 3, figsize=(13, 3.8 * len(maps)), squeeze=False, layout="constrained"
    )
    edges = [
        result.origin[k] + np.arange(result.count.shape[k] + 1) * result.voxel for k in range(3)
    ]
    planes = [(0, 1, 2, "top (x, y)"), (0, 2, 1, "front (x, z)"), (1, 2, 0, "side (y, z)")]
    names = "xyz"
    for row, (grid, label) in enumerate(maps.values()):
        finite = grid[np.isfinite(grid)]
        top = float(finite.max()) if finite.size else 1.0
        for column, (a, b, along, title) in enumerate(planes):
            axis = axes[row, column]
            with warnings.catch_warnings():  # columns nothing reached: NaN, drawn blank
                warnings.simplefilter("ignore", RuntimeWarning)
                image = (
                    np.nanmax(grid, axis=along)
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
        figure.colorbar(mesh, ax=axes[row].tolist(), shrink=0.85, label=label)
    figure.suptitle(_title(result, units), fontsize=10)
    figure.savefig(file, dpi=110)
    plt.close(figure)
    return file


def points(result: Workspace, units: Units, file: Path) -> Path:
    """The reached voxels' centres in 3-D, coloured by the reachability index, cut open at the
    middle of y so that the inside shows."""
    centres, index = result.centers()
    if len(centres):
        middle = (centres[:, 1].min() + centres[:, 1].max()) / 2
        keep = centres[:, 1] <= middle
        centres, index = centres[keep], index[keep]
    step = max(1, len(centres) // MAX_POINTS)
    centres, index = centres[::step] / units.to_m, index[::step]
    values = result.reachability[tuple(index.T)]
    figure = plt.figure(figsize=(8, 7))
    axis = figure.add_subplot(projection="3d")
    cloud = axis.scatter(*centres.T, c=values, s=3, cmap="viridis", vmin=0, depthshade=False)
    axis.set_xlabel(f"x [{units.length}]")
    axis.set_ylabel(f"y [{units.length}]")
    axis.set_zlabel(f"z [{units.length}]")
    axis.set_box_aspect(np.ptp(centres, axis=0) + 1e-9 if len(centres) else (1, 1, 1))
    figure.colorbar(cloud, ax=axis, shrink=0.7, label="reachability index")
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
    for name, (grid, _) in maps.items():
        values = np.nan_to_num(grid[tuple(index.T)]).astype(np.float32)
        traces.append(
            go.Scatter3d(
                x=centres[:, 0],
                y=centres[:, 1],
                z=centres[:, 2],
                mode="markers",
                name=name,
                visible=name == "reachability",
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
