"""``cad: {file: robot.FCStd, joints: from-cad}``: a FreeCAD Assembly's mechanism (read by
:mod:`cad2sim.io.freecad.kinematics`) merged into the spec at every load, the spec winning field
by field, converted into the spec's units (the CAD's mm and deg where it names none)."""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from pathlib import Path, PurePosixPath
from typing import Any

from cad2sim.ground.errors import Cad2SimWarning, ModelError, Problem
from cad2sim.ground.transforms import Array
from cad2sim.ground.units import Units
from cad2sim.io.frames_csv import FrameRow
from cad2sim.io.freecad.kinematics import CadKinematics, read_kinematics

FROM_CAD = "from-cad"  # cad: {file: ..., joints: from-cad}
CAD_UNITS = {"length": "mm", "angle": "deg"}


def live_spec(
    raw: Mapping[str, Any], folder: Path
) -> tuple[dict[str, Any], list[FrameRow], list[Problem]]:
    """A spec with ``cad: {file, joints: from-cad}``, completed from the FreeCAD Assembly: its
    links, joints, tree, substructures, couplings, tolerances and parts where the spec gives
    none (joints merged entry by entry, the spec's fields winning), in the spec's units (the
    CAD's mm and deg where it names none), and the joint frames as rows (m)."""
    cad = raw["cad"]
    file = PurePosixPath(str(cad.get("file", "")).replace("\\", "/"))
    if file.is_absolute() or ".." in file.parts or not file.parts:
        return dict(raw), [], []  # the spec's own check reports the path
    path = folder / file
    try:
        kinematics = read_kinematics(path)
    except ModelError as error:
        return dict(raw), [], list(error.problems)
    for warning in kinematics.assembly.files.warnings:
        warnings.warn(Cad2SimWarning(warning), stacklevel=2)
    spec = dict(raw)
    spec.setdefault("units", dict(CAD_UNITS))  # a spec that names none is in the CAD's
    units = _units(spec["units"])
    entries = _converted(kinematics, units) if units is not None else kinematics.spec()
    for key in ("links", "tree", "substructures", "couplings", "tolerances"):
        if key in entries and key not in raw:
            spec[key] = entries[key]
    joints = {str(k): dict(v) for k, v in entries["joints"].items()}
    own = raw.get("joints")
    if isinstance(own, Mapping):
        for key, body in own.items():
            joints[str(key)] = {
                **joints.get(str(key), {}),
                **(body if isinstance(body, Mapping) else {}),
            }
    spec["joints"] = joints
    if not cad.get("parts"):
        spec["cad"] = {
            **cad,
            "parts": {kinematics.labels[n - 1]: [part] for n, part in kinematics.parts.items()},
        }
    label = file.name
    rows = [
        FrameRow(name, _metres(T), n, file=label, where=f"{name} (a FreeCAD joint's JCS)")
        for n, (name, T) in enumerate(kinematics.frames.items())
    ]
    return spec, rows, []


def _metres(T: Array) -> Array:
    out = T.copy()
    out[:3, 3] *= 1e-3
    return out


def _units(raw: object) -> Units | None:
    """The spec's units, or None where they are not readable (the spec's check says why)."""
    if not isinstance(raw, Mapping):
        return None
    units = Units(**{k: v for k, v in raw.items() if k in ("length", "angle", "mass")})
    try:
        units.to_m, units.to_rad  # noqa: B018  (unknown names raise)
    except KeyError:
        return None
    return units


def _converted(kinematics: CadKinematics, units: Units) -> dict[str, Any]:
    """The CAD's spec entries (mm, deg) in ``units``."""
    length, angle = 1e-3 / units.to_m, (math.pi / 180) / units.to_rad
    entries = kinematics.spec()
    for body in entries["joints"].values():
        if "limits" in body:
            scale = angle if body["type"] == "revolute" else length
            body["limits"] = [round(v * scale, 12) for v in body["limits"]]
    for body in entries.get("couplings", []):
        if "pitch" in body:
            body["pitch"] = body["pitch"] * length
    if "tolerances" in entries:
        t = entries["tolerances"]
        entries["tolerances"] = {"position": t["position"] * length, "angle": t["angle"] * angle}
    return entries
