"""Inertials that are physical but implausible: what `check` warns about (not an error: the
model is valid, but a simulator may explode on it, as the iCub shoulder did in Gazebo).

For every link that moves (a moving joint on its path from the base):
- a mass under a thousandth of the median moving link's;
- an apparent inertia far too small for the link's size: the smallest principal moment under a
  millionth of m·L², L the largest distance from the COM to the link's frames (its joints), or
  a radius of gyration under 0.1 mm whatever the link's size (a point mass);
- a COM far from the link: more than three times the link's span (the largest distance between
  its frames) from every frame on it and more than 25 cm; for a link with one frame (a leaf: a
  foot, a head), more than a metre (a COM given in mm where m are read lands there).
"""

from __future__ import annotations

import numpy as np

from cad2sim.model.model import Model

MASS_FRACTION = 1e-3
INERTIA_FRACTION = 1e-6
GYRATION_AT_LEAST = 1e-4  # m
FAR = 3.0  # link spans
FAR_AT_LEAST = 0.25  # m
FAR_FROM_A_LEAF = 1.0  # m


def inertial_warnings(model: Model) -> list[str]:
    """One line per implausible inertial, with the link and the numbers in model units."""
    moving: dict[int, bool] = {model.links[0].index: False}
    for link in model.links[1:]:
        key = model.parent.get(link.index)
        if key is None:
            moving[link.index] = False
            continue
        moving[link.index] = bool(model.joint[key].variables) or moving.get(key[0], False)
    masses = [
        model.inertials[k].mass for k, moves in moving.items() if moves and k in model.inertials
    ]
    if not masses:
        return []
    median = float(np.median(masses))
    u = model.units
    points: dict[int, list[np.ndarray]] = {}
    for frame in model.frames:
        points.setdefault(frame.link, []).append(np.asarray(frame.pose)[:3, 3])
    out = []
    for link in model.links:
        inertial = model.inertials.get(link.index)
        if not moving[link.index] or inertial is None:
            continue
        name, mass = link.name, inertial.mass
        if mass < MASS_FRACTION * median:
            out.append(
                f"link {name}: mass {mass / u.to_kg:.3g} {u.mass} is near zero for a moving link "
                f"(the median moving link has {median / u.to_kg:.3g} {u.mass})"
            )
        anchors = np.array(points.get(link.index, []))
        if not len(anchors):
            continue
        com = np.asarray(inertial.com)
        reach = float(np.linalg.norm(anchors - com, axis=1).max())
        smallest = float(np.linalg.eigvalsh(np.asarray(inertial.inertia)).min())
        if smallest < mass * max(INERTIA_FRACTION * reach**2, GYRATION_AT_LEAST**2):
            area = f"{u.mass}*{u.length}^2"
            scale = u.to_kg * u.to_m**2
            out.append(
                f"link {name}: smallest principal inertia {smallest / scale:.3g} {area} is "
                f"tiny for {mass / u.to_kg:.3g} {u.mass} spread over "
                f"{reach / u.to_m:.3g} {u.length} (a point mass?)"
            )
        span = float(np.ptp(anchors, axis=0).max()) if len(anchors) > 1 else 0.0
        nearest = float(np.linalg.norm(anchors - com, axis=1).min())
        if nearest > (max(FAR * span, FAR_AT_LEAST) if span > 0 else FAR_FROM_A_LEAF):
            out.append(
                f"link {name}: COM {', '.join(f'{x / u.to_m:.4g}' for x in com)} {u.length} is "
                f"{nearest / u.to_m:.3g} {u.length} from the nearest frame on the link "
                f"(its frames span {span / u.to_m:.3g} {u.length}): in the right axes and units?"
            )
    return out
