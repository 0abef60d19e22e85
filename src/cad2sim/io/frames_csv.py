"""Read ``frames.csv``: every frame's pose at the zero configuration, as a CAD tool exports it.

Columns ``frame,x,y,z`` then either ``qw,qx,qy,qz`` or ``r11..r33`` (row major).  CAD tools round
their output, so rotations that are slightly off are re-orthonormalised; ones clearly not a
rotation are rejected.
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cad2sim.ground import files
from cad2sim.ground.errors import Problem
from cad2sim.ground.text import shown, shown_name
from cad2sim.ground.transforms import Array, nearest_rotation, quat_to_matrix
from cad2sim.ground.units import Units

POSITION = ["x", "y", "z"]
QUATERNION = ["qw", "qx", "qy", "qz"]
MATRIX = [f"r{a}{b}" for a in (1, 2, 3) for b in (1, 2, 3)]
# Largest deviation from orthonormality (|R^T R - I|, |1 - |q||) still taken as CAD rounding.
ROTATION_TOLERANCE = 1e-3


@dataclass(frozen=True, slots=True)  # slots: a table may hold a million of them
class FrameRow:
    name: str
    pose: Array  # (4, 4), meters
    line: int
    file: str | None = None  # where the frame came from, when not the frames table
    where: str | None = None


def read_frames(path: Path, label: str, units: Units) -> tuple[list[FrameRow], list[Problem]]:
    """Parse the frames table (it must resolve inside its folder); positions are converted
    from ``units.length`` to meters."""
    try:
        text = files.read_text(path, encoding="utf-8-sig", inside=path.parent)
        found = _header(text)
    except files.UnreadableFileError as error:
        return [], [Problem(label, "", str(error))]
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        return [], [Problem(label, "", f"cannot be read: {shown(str(error))}")]
    if found is None:
        return [], [Problem(label, "", "is empty; expected a header row and one row per frame")]
    header_line, header = found
    columns = [c.lower() for c in header]
    rotation = _rotation_columns(columns)
    if columns[:4] != ["frame", *POSITION] or rotation is None:
        return [], [
            Problem(
                label,
                f"line {header_line}",
                "header must be frame,x,y,z followed by qw,qx,qy,qz or r11,...,r33; "
                f"found {shown_name(','.join(header))}",
            )
        ]
    fast = _simple_table(text, header_line, len(columns))
    problems: list[Problem] = []
    if fast is not None:
        names, values_array = fast
        lines_of = list(range(header_line + 1, header_line + 1 + len(names)))
    else:
        try:
            body = _numbered_rows(text)[1:]
        except csv.Error as error:
            return [], [Problem(label, "", f"cannot be read: {shown(str(error))}")]
        names, lines_of, values_array = _careful_table(body, columns, label, problems)
        if not names:
            return [], problems
    rotations, bad = _rotations(values_array[:, 3:], rotation)
    for k, message in bad.items():
        problems.append(Problem(label, f"line {lines_of[k]} ({shown_name(names[k])})", message))
    poses = np.zeros((len(names), 4, 4))
    poses[:, :3, :3] = rotations
    poses[:, :3, 3] = values_array[:, :3] * units.to_m
    poses[:, 3, 3] = 1.0
    rows = [
        FrameRow(name, poses[k], line)
        for k, (name, line) in enumerate(zip(names, lines_of, strict=True))
        if k not in bad
    ]
    return rows, problems


def _header(text: str) -> tuple[int, list[str]] | None:
    """The first line that is neither blank nor a comment: its number and its cells."""
    for n, line in enumerate(io.StringIO(text)):  # lazily: the header is near the top
        if line.strip() and not line.lstrip().startswith("#"):
            return n + 1, [c.strip() for c in next(csv.reader([line]))]
    return None


def _numbered_rows(text: str) -> list[tuple[int, list[str]]]:
    """Every line that is neither blank nor a comment, with its number, split into cells."""
    content = [
        (n + 1, line)
        for n, line in enumerate(text.splitlines())
        if line.strip() and not line.lstrip().startswith("#")
    ]
    rows = csv.reader([line for _, line in content])  # the cells, split in C
    return [(n, cells) for (n, _), cells in zip(content, rows, strict=True)]


def _careful_table(
    body: list[tuple[int, list[str]]], columns: list[str], label: str, problems: list[Problem]
) -> tuple[list[str], list[int], Array]:
    """Names, line numbers and numbers of the good rows, every bad row one problem."""
    complete = [(line, cells) for line, cells in body if len(cells) == len(columns)]
    problems += [
        Problem(label, f"line {line}", f"expected {len(columns)} columns, found {len(cells)}")
        for line, cells in body
        if len(cells) != len(columns)
    ]
    table, usable = _table(complete, columns, label, problems)
    names: list[str] = []
    lines_of: list[int] = []
    kept: list[int] = []
    first_line: dict[str, int] = {}
    for k in usable:
        line, cells = complete[k]
        name = cells[0].strip()
        if name in first_line:
            problems.append(
                Problem(
                    label,
                    f"line {line}",
                    f"frame {shown_name(name)} is listed twice (first on line {first_line[name]})",
                )
            )
            continue
        first_line[name] = line
        names.append(name)
        lines_of.append(line)
        kept.append(k)
    if not kept:
        return [], [], np.zeros((0, len(columns) - 1))
    return names, lines_of, table[kept]


def _simple_table(text: str, header_line: int, width: int) -> tuple[list[str], Array] | None:
    """The common case in one pass of numpy's reader: after the header only data rows (no
    comments, blank lines or quotes), every number finite, every name once.  None when the file
    is not that simple; the careful path then finds and reports every problem."""
    body = text.split("\n", header_line)[-1] if text.count("\n") >= header_line else ""
    lines = body.splitlines()
    if not lines or '"' in body or "#" in body or any(not line.strip() for line in lines):
        return None
    try:
        values = np.loadtxt(
            io.StringIO(body), delimiter=",", usecols=range(1, width), dtype=float, ndmin=2
        )
    except ValueError:
        return None
    names = [line.partition(",")[0].strip() for line in lines]
    if len(values) != len(names) or not np.isfinite(values).all() or len(set(names)) < len(names):
        return None
    return names, values


def _rotation_columns(columns: list[str]) -> str | None:
    if columns[4:] == QUATERNION:
        return "quaternion"
    if columns[4:] == MATRIX:
        return "matrix"
    return None


def _table(
    rows: list[tuple[int, list[str]]], columns: list[str], label: str, problems: list[Problem]
) -> tuple[Array, list[int]]:
    """The numeric cells of every row as one (N, columns) array, parsed by numpy in one pass,
    and the rows whose cells are all finite numbers; each other row is one problem."""
    try:
        table = np.array([cells[1:] for _, cells in rows], dtype=float).reshape(len(rows), -1)
    except ValueError:  # some cell is no number: find which, row by row (the slow path)
        table = np.full((len(rows), len(columns) - 1), np.nan)
        for k, (_, cells) in enumerate(rows):
            with contextlib.suppress(ValueError):  # the row stays NaN: reported below
                table[k] = [float(cell) for cell in cells[1:]]
    finite = np.isfinite(table).all(axis=1)
    for k in np.flatnonzero(~finite):
        line, cells = rows[k]
        problems.append(
            Problem(label, f"line {line} ({shown_name(cells[0])})", _bad_cells(cells, columns))
        )
    return table, [int(k) for k in np.flatnonzero(finite)]


def _bad_cells(cells: list[str], columns: list[str]) -> str:
    """What is wrong with a row's numeric cells."""
    bad = []
    for cell, column in zip(cells[1:], columns[1:], strict=True):
        try:
            if not math.isfinite(float(cell)):
                bad.append(f"{column}={shown(cell)} is not finite")
        except ValueError:
            bad.append(f"{column}={shown(cell)} is not a number")
    return "; ".join(bad)


def _rotations(values: Array, kind: str) -> tuple[Array, dict[int, str]]:
    """Rotation matrices (N, 3, 3) from the rotation columns of every row, CAD rounding taken
    out, and the rows that are no rotation (row -> why), all rows at once."""
    bad: dict[int, str] = {}
    if kind == "quaternion":
        norms = np.linalg.norm(values, axis=1)
        for k in np.flatnonzero(np.abs(norms - 1.0) > ROTATION_TOLERANCE):
            bad[int(k)] = (
                f"quaternion has norm {norms[k]:.6g}; expected a unit quaternion "
                f"(within {ROTATION_TOLERANCE})"
            )
        safe = np.where(norms[:, None] > 0, values, [1.0, 0.0, 0.0, 0.0])
        return quat_to_matrix(safe), bad
    M = values.reshape(-1, 3, 3)
    deviation = np.abs(np.swapaxes(M, 1, 2) @ M - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(M)
    for k in np.flatnonzero((deviation > ROTATION_TOLERANCE) | (det < 0)):
        bad[int(k)] = (
            f"r11..r33 is not a rotation matrix: |R^T R - I| = {deviation[k]:.3g} "
            f"(tolerance {ROTATION_TOLERANCE}), det = {det[k]:.6g} (expected 1)"
        )
    good = np.where(((deviation <= ROTATION_TOLERANCE) & (det >= 0))[:, None, None], M, np.eye(3))
    return nearest_rotation(good), bad
