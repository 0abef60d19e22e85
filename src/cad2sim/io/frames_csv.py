"""Read ``frames.csv``: every frame's pose at the zero configuration, as a CAD tool exports it.

Columns ``frame,x,y,z`` then either ``qw,qx,qy,qz`` or ``r11..r33`` (row major).  CAD tools round
their output, so rotations that are slightly off are re-orthonormalised; ones clearly not a
rotation are rejected.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cad2sim.errors import Problem
from cad2sim.text import shown
from cad2sim.transforms import Array, from_rt, nearest_rotation, quat_to_matrix
from cad2sim.units import Units

POSITION = ["x", "y", "z"]
QUATERNION = ["qw", "qx", "qy", "qz"]
MATRIX = [f"r{a}{b}" for a in (1, 2, 3) for b in (1, 2, 3)]
# Largest deviation from orthonormality (|R^T R - I|, |1 - |q||) still taken as CAD rounding.
ROTATION_TOLERANCE = 1e-3


@dataclass(frozen=True)
class FrameRow:
    name: str
    pose: Array  # (4, 4), meters
    line: int
    file: str | None = None  # where the frame came from, when not the frames table
    where: str | None = None


def read_frames(path: Path, label: str, units: Units) -> tuple[list[FrameRow], list[Problem]]:
    """Parse the frames table; positions are converted from ``units.length`` to meters."""
    try:
        with path.open(newline="", encoding="utf-8-sig") as handle:
            lines = list(csv.reader(handle))
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        return [], [Problem(label, "", f"cannot be read: {error}")]
    numbered = [
        (n + 1, [c.strip() for c in row])
        for n, row in enumerate(lines)
        if row and any(c.strip() for c in row) and not row[0].lstrip().startswith("#")
    ]
    if not numbered:
        return [], [Problem(label, "", "is empty; expected a header row and one row per frame")]
    header_line, header = numbered[0]
    columns = [c.lower() for c in header]
    rotation = _rotation_columns(columns)
    if columns[:4] != ["frame", *POSITION] or rotation is None:
        return [], [
            Problem(
                label,
                f"line {header_line}",
                "header must be frame,x,y,z followed by qw,qx,qy,qz or r11,...,r33; "
                f"found {','.join(header)}",
            )
        ]
    problems: list[Problem] = []
    rows: list[FrameRow] = []
    first_line: dict[str, int] = {}
    for line, cells in numbered[1:]:
        where = f"line {line}"
        if len(cells) != len(columns):
            problems.append(
                Problem(label, where, f"expected {len(columns)} columns, found {len(cells)}")
            )
            continue
        name = cells[0]
        values = _numbers(cells[1:], columns[1:], label, f"{where} ({name})", problems)
        if values is None:
            continue
        if name in first_line:
            problems.append(
                Problem(
                    label,
                    f"{where}",
                    f"frame {name} is listed twice (first on line {first_line[name]})",
                )
            )
            continue
        first_line[name] = line
        R = _rotation(values[3:], rotation, label, f"{where} ({name})", problems)
        if R is not None:
            rows.append(FrameRow(name, from_rt(R, np.array(values[:3]) * units.to_m), line))
    return rows, problems


def _rotation_columns(columns: list[str]) -> str | None:
    if columns[4:] == QUATERNION:
        return "quaternion"
    if columns[4:] == MATRIX:
        return "matrix"
    return None


def _numbers(
    cells: list[str], columns: list[str], label: str, where: str, problems: list[Problem]
) -> list[float] | None:
    values: list[float] = []
    bad = []
    for cell, column in zip(cells, columns, strict=True):
        try:
            value = float(cell)
        except ValueError:
            bad.append(f"{column}={shown(cell)} is not a number")
            continue
        if not math.isfinite(value):
            bad.append(f"{column}={shown(cell)} is not finite")
        values.append(value)
    if bad:
        problems.append(Problem(label, where, "; ".join(bad)))
        return None
    return values


def _rotation(
    values: list[float], kind: str, label: str, where: str, problems: list[Problem]
) -> Array | None:
    if kind == "quaternion":
        norm = float(np.linalg.norm(values))
        if abs(norm - 1.0) > ROTATION_TOLERANCE:
            problems.append(
                Problem(
                    label,
                    where,
                    f"quaternion has norm {norm:.6g}; expected a "
                    f"unit quaternion (within {ROTATION_TOLERANCE})",
                )
            )
            return None
        return quat_to_matrix(values)
    M = np.array(values).reshape(3, 3)
    deviation = float(np.abs(M.T @ M - np.eye(3)).max())
    det = float(np.linalg.det(M))
    if deviation > ROTATION_TOLERANCE or det < 0:
        problems.append(
            Problem(
                label,
                where,
                f"r11..r33 is not a rotation matrix: |R^T R - I| = "
                f"{deviation:.3g} (tolerance {ROTATION_TOLERANCE}), "
                f"det = {det:.6g} (expected 1)",
            )
        )
        return None
    return nearest_rotation(M)
