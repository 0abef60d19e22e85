"""Regenerate the example model folders as a CAD user would export them.

Each example is drawn here the way a designer would place it in CAD: joint anchor points with their
axes, the two frames of every joint (turned about the axis by whatever the part's sketch gave),
frames of interest, and simple solid shapes per link.  The script writes what a CAD export holds:
``frames.csv`` (rounded like CAD output), ``meshes/*.stl`` (CAD origin, mm), ``dynamics.yaml``
(mass properties of the shapes with a density, as CAD's mass-property tool reports them) and the
spec.  Run ``python examples/generate.py`` from the repository root.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import trimesh

HERE = Path(__file__).resolve().parent
ALUMINIUM = 2.7e-6  # kg/mm^3
STEEL = 7.85e-6  # kg/mm^3


def _tidy(value: float, spec: str) -> str:
    """A number as CAD prints it, without -0 or round-off dust such as 1e-13."""
    text = format(0.0 if abs(value) < 1e-12 else value, spec)
    return text[1:] if text.startswith("-") and float(text) == 0 else text


def rot(axis: str, deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    a, b = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[axis]
    R = np.eye(4)
    R[a, a], R[a, b], R[b, a], R[b, b] = c, -s, s, c
    return R


def trans(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def frame_at(origin, z, x_hint) -> np.ndarray:
    """A frame with its origin, z axis along ``z`` and x as close to ``x_hint`` as possible."""
    z = np.asarray(z, float) / np.linalg.norm(z)
    x = np.asarray(x_hint, float) - np.dot(x_hint, z) * z
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = origin
    return T


def dh(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """Classic Denavit-Hartenberg link transform (angles in degrees)."""
    return rot("z", theta) @ trans(0, 0, d) @ trans(a, 0, 0) @ rot("x", alpha)


def mdh(alpha: float, a: float, theta: float, d: float) -> np.ndarray:
    """Modified (Craig) Denavit-Hartenberg link transform (angles in degrees)."""
    return rot("x", alpha) @ trans(a, 0, 0) @ rot("z", theta) @ trans(0, 0, d)


class Example:
    """Collects frames, shapes and the spec of one example, then writes its folder."""

    def __init__(self, name: str, rotation: str, digits: int):
        self.name = name
        self.rotation = rotation  # "quaternion" or "matrix" columns in frames.csv
        self.digits = digits
        self.frames: dict[str, np.ndarray] = {}
        self.shapes: dict[str, list[trimesh.Trimesh]] = {}
        self.density: dict[str, float] = {}

    def joint(self, i: int, j: int, T_world_anchor: np.ndarray, offset_deg: float = 0.0) -> None:
        """The two frames of joint J_ij at an anchor; F_i_j_j turned ``offset_deg`` about z."""
        self.frames[f"F_{i}_{j}_{i}"] = T_world_anchor
        self.frames[f"F_{i}_{j}_{j}"] = T_world_anchor @ rot("z", offset_deg)

    def frame(self, link: int, label: str, T: np.ndarray) -> None:
        self.frames[f"F_{link}_{label}"] = T

    def rod(self, link: str, p0, p1, radius: float, density: float = ALUMINIUM) -> None:
        """A solid rod from p0 to p1; a ball where the two nearly coincide."""
        p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
        if np.linalg.norm(p1 - p0) < 1.0:
            mesh = trimesh.creation.icosphere(subdivisions=2, radius=radius)
            mesh.apply_translation(p0)
        else:
            mesh = trimesh.creation.cylinder(radius=radius, segment=[p0, p1], sections=32)
        self._add(link, mesh, density)

    def box(self, link: str, center, size, density: float = ALUMINIUM) -> None:
        self._add(link, trimesh.creation.box(extents=size, transform=trans(*center)), density)

    def _add(self, link: str, mesh: trimesh.Trimesh, density: float) -> None:
        self.shapes.setdefault(link, []).append(mesh)
        self.density[link] = density

    def write(self, spec: str, spec_file: str = "mechanism.yaml") -> None:
        folder = HERE / self.name
        if folder.exists():
            shutil.rmtree(folder)
        (folder / "meshes").mkdir(parents=True)
        (folder / spec_file).write_text(spec.lstrip())
        self._write_frames(folder / "frames.csv")
        dynamics = [
            "# Mass properties as the CAD's mass tool reports them (kg, mm, kg*mm^2),\n"
            "# COM in the CAD origin, inertia about the COM in CAD axes."
        ]
        for link, parts in self.shapes.items():
            mesh = trimesh.util.concatenate(parts)
            mesh.export(folder / "meshes" / f"{link}.stl")
            mass = mesh.volume * self.density[link]
            inertia = mesh.moment_inertia * self.density[link]
            com = mesh.center_mass
            numbers = [
                inertia[0, 0],
                inertia[1, 1],
                inertia[2, 2],
                inertia[0, 1],
                inertia[0, 2],
                inertia[1, 2],
            ]
            dynamics.append(
                f"{link}:\n  mass: {mass:.6g}\n"
                f"  com: [{', '.join(_tidy(c, '.4f') for c in com)}]\n"
                f"  inertia: [{', '.join(_tidy(v, '.6g') for v in numbers)}]"
            )
        (folder / "dynamics.yaml").write_text("\n".join(dynamics) + "\n")

    def _write_frames(self, path: Path) -> None:
        header = ["frame", "x", "y", "z"]
        header += (
            ["qw", "qx", "qy", "qz"]
            if self.rotation == "quaternion"
            else [f"r{a}{b}" for a in (1, 2, 3) for b in (1, 2, 3)]
        )
        lines = [",".join(header)]
        for name, T in self.frames.items():
            if self.rotation == "quaternion":
                rotation = trimesh.transformations.quaternion_from_matrix(T)  # w, x, y, z
                rotation = rotation if rotation[0] >= 0 else -rotation
            else:
                rotation = T[:3, :3].ravel()
            values = [*T[:3, 3], *rotation]
            lines.append(",".join([name, *(_tidy(v, f".{self.digits}f") for v in values)]))
        path.write_text("\n".join(lines) + "\n")


def planar_2r() -> None:
    """Two-link planar arm, 300 mm and 250 mm, on a base plate; rotations as quaternions."""
    ex = Example("planar_2r", "quaternion", 6)
    z0 = 80.0
    ex.joint(1, 2, frame_at([0, 0, z0], [0, 0, 1], [1, 0, 0]), offset_deg=30)
    ex.joint(2, 3, frame_at([300, 0, z0], [0, 0, 1], [0, 1, 0]), offset_deg=-45)
    ex.frame(3, "tcp", frame_at([550, 0, z0], [0, 0, 1], [1, 0, 0]))
    ex.box("base", [0, 0, 35], [160, 160, 70])
    ex.rod("upper", [0, 0, z0], [300, 0, z0], 25)
    ex.rod("fore", [300, 0, z0 + 30], [550, 0, z0 + 30], 18)
    ex.write("""
# Planar 2R arm: upper arm 300 mm, forearm 250 mm, both axes vertical.
name: planar_2r
units: {length: mm, angle: deg, mass: kg}
links:
  1: base
  2: upper
  3: fore
joints:
  1-2: {type: revolute, limits: [-160, 160], velocity: 180, effort: 30}
  2-3: {type: revolute, limits: [-150, 150], velocity: 240, effort: 12}
""")


def scara() -> None:
    """SCARA (RRPR) with a quill that strokes down; rotation matrices rounded to 6 decimals."""
    ex = Example("scara", "matrix", 6)
    down = [0, 0, -1]
    ex.joint(1, 2, frame_at([0, 0, 400], [0, 0, 1], [1, 0, 0]), offset_deg=30)
    ex.joint(2, 3, frame_at([325, 0, 420], [0, 0, 1], [1, 1, 0]), offset_deg=-60)
    ex.joint(3, 4, frame_at([550, 0, 420], down, [1, 0, 0]), offset_deg=90)
    ex.joint(4, 5, frame_at([550, 0, 200], down, [0, 1, 0]), offset_deg=15)
    ex.frame(5, "tool", frame_at([550, 0, 150], down, [1, 0, 0]))
    ex.frame(1, "mount", frame_at([0, 0, 0], [0, 0, 1], [1, 0, 0]))
    ex.rod("base", [0, 0, 0], [0, 0, 400], 70, STEEL)
    ex.rod("arm1", [0, 0, 405], [325, 0, 405], 40)
    ex.rod("arm2", [325, 0, 435], [550, 0, 435], 30)
    ex.rod("quill", [550, 0, 200], [550, 0, 640], 12, STEEL)
    ex.rod("tool", [550, 0, 150], [550, 0, 200], 20)
    ex.write("""
# SCARA, 325 mm + 225 mm arms, 200 mm quill stroke (positive = down), tool roll.
name: scara
units: {length: mm, angle: deg, mass: kg}
links:
  1: base
  2: arm1
  3: arm2
  4: quill
  5: tool
joints:
  1-2: {type: revolute, limits: [-132, 132], velocity: 420, effort: 80}
  2-3: {type: revolute, limits: [-150, 150], velocity: 720, effort: 40}
  3-4: {type: prismatic, limits: [0, 200], velocity: 1100, effort: 200}
  4-5: {type: revolute, limits: [-360, 360], velocity: 2000, effort: 5}
tree: [1-2, 2-3, 3-4, 4-5]
end_effectors: [F_5_tool]
""")


# Classic DH table of the 6R arm (theta offset at the CAD pose, d, a, alpha), mm and deg.
ARM_6R_DH = [
    (0, 400, 25, -90),
    (-90, 0, 455, 0),
    (0, 0, 35, -90),
    (0, 420, 0, 90),
    (0, 0, 0, -90),
    (0, 80, 0, 0),
]
ARM_6R_BASE = trans(1200, -350, 600) @ rot("z", 30)  # pedestal in the cell
ARM_6R_TOOL = trans(0, 40, 160) @ rot("x", -20) @ rot("z", 45)  # angled gripper on the flange


def arm_6r() -> None:
    """6R industrial arm on a pedestal, frames turned about their axes arbitrarily."""
    ex = Example("arm_6r", "matrix", 9)
    rng = np.random.default_rng(6)
    T = ARM_6R_BASE.copy()
    anchors = []
    for n, (theta, d, a, alpha) in enumerate(ARM_6R_DH):
        shift = rng.uniform(-60, 60)  # CAD anchors sit at the bearings, anywhere on the axis
        anchor = T @ trans(0, 0, shift) @ rot("z", rng.uniform(-180, 180))
        ex.joint(n + 1, n + 2, anchor, offset_deg=rng.uniform(-180, 180))
        anchors.append(anchor[:3, 3])
        T = T @ dh(theta, d, a, alpha)
    ex.frame(7, "flange", T)
    ex.frame(7, "tool", T @ ARM_6R_TOOL)
    ex.frame(1, "cell", np.eye(4))
    names = ["pedestal", "turret", "lower_arm", "elbow", "forearm", "wrist", "flange"]
    ex.rod(names[0], ARM_6R_BASE[:3, 3] - [0, 0, 600], ARM_6R_BASE[:3, 3], 150, STEEL)
    points = [*anchors, T[:3, 3]]
    for n in range(1, 7):
        ex.rod(names[n], points[n - 1], points[n], 60 - 7 * n)
    ex.write("""
# 6R industrial arm (6 kg class) on a 600 mm pedestal, rotated 30 deg in the cell.
name: arm_6r
units: {length: mm, angle: deg, mass: kg}
links: {1: pedestal, 2: turret, 3: lower_arm, 4: elbow, 5: forearm, 6: wrist, 7: flange}
joints:
  1-2: {type: revolute, limits: [-170, 170], velocity: 360, effort: 300}
  2-3: {type: revolute, limits: [-190, 45], velocity: 300, effort: 300}
  3-4: {type: revolute, limits: [-120, 156], velocity: 360, effort: 150}
  4-5: {type: revolute, limits: [-185, 185], velocity: 380, effort: 40}
  5-6: {type: revolute, limits: [-120, 120], velocity: 300, effort: 40}
  6-7: {type: revolute, limits: [-350, 350], velocity: 600, effort: 20}
tolerances: {position: 0.001, angle: 0.001}
end_effectors: [F_7_tool]
""")


# Modified DH table of the 7-DoF arm (alpha, a, theta at the CAD pose, d), mm and deg.
ARM_7DOF_MDH = [
    (0, 0, 0, 333),
    (-90, 0, 0, 0),
    (90, 0, 0, 316),
    (90, 82.5, -90, 0),
    (-90, -82.5, 0, 384),
    (90, 0, 90, 0),
    (90, 88, 45, 0),
]
ARM_7DOF_FLANGE = trans(0, 0, 107) @ rot("z", -45)


def arm_7dof() -> None:
    """7-DoF collaborative arm of real proportions (modified DH), quaternions, 10 digits."""
    ex = Example("arm_7dof", "quaternion", 10)
    T = np.eye(4)
    anchors = []
    for n, (alpha, a, theta, d) in enumerate(ARM_7DOF_MDH):
        axis = T @ mdh(alpha, a, theta, 0)  # joint n+1 turns about z of this frame
        ex.joint(n + 1, n + 2, axis @ trans(0, 0, d), offset_deg=20 * n - 50)
        anchors.append((axis @ trans(0, 0, d))[:3, 3])
        T = axis @ trans(0, 0, d)
    ex.frame(8, "flange", T @ ARM_7DOF_FLANGE)
    ex.frame(8, "tcp", T @ ARM_7DOF_FLANGE @ trans(0, 0, 103.4))
    names = ["base", "link1", "link2", "link3", "link4", "link5", "link6", "link7"]
    ex.rod(names[0], [0, 0, 0], [0, 0, 140], 70)
    points = [*anchors, (T @ ARM_7DOF_FLANGE)[:3, 3]]
    for n in range(1, 8):
        ex.rod(names[n], points[n - 1], points[n], 55 - 4 * n)
    ex.write("""
# 7-DoF collaborative arm (3 kg payload class), modified-DH proportions.
name: arm_7dof
units: {length: mm, angle: deg, mass: kg}
links: {1: base, 2: link1, 3: link2, 4: link3, 5: link4, 6: link5, 7: link6, 8: link7}
joints:
  1-2: {type: revolute, limits: [-166, 166], velocity: 150, effort: 87}
  2-3: {type: revolute, limits: [-101, 101], velocity: 150, effort: 87}
  3-4: {type: revolute, limits: [-166, 166], velocity: 150, effort: 87}
  4-5: {type: revolute, limits: [-86, 86], velocity: 150, effort: 87}
  5-6: {type: revolute, limits: [-166, 166], velocity: 180, effort: 12}
  6-7: {type: revolute, limits: [-91, 123], velocity: 180, effort: 12}
  7-8: {type: revolute, limits: [-166, 166], velocity: 180, effort: 12}
end_effectors: [F_8_tcp]
""")


def screw_jack() -> None:
    """Screw jack: a spindle with a 6 mm lead lifts, a swivel top plate turns freely on it."""
    ex = Example("screw_jack", "quaternion", 6)
    ex.joint(1, 2, frame_at([0, 0, 150], [0, 0, 1], [1, 0, 0]))
    ex.joint(2, 3, frame_at([0, 0, 420], [0, 0, 1], [1, 0, 0]), offset_deg=90)
    ex.frame(3, "top", frame_at([0, 0, 440], [0, 0, 1], [1, 0, 0]))
    ex.rod("housing", [0, 0, 0], [0, 0, 150], 60, STEEL)
    ex.rod("spindle", [0, 0, 60], [0, 0, 420], 16, STEEL)
    ex.rod("top_plate", [0, 0, 420], [0, 0, 440], 50, STEEL)
    ex.write("""
# Screw jack: Tr32x6 spindle (lead 6 mm per turn), 60 mm of travel, swivel top plate.
name: screw_jack
units: {length: mm, angle: deg, mass: kg}
links:
  1: housing
  2: spindle
  3: top_plate
joints:
  1-2: {type: screw, lead: 6, limits: [0, 3600], velocity: 1800, effort: 25}
  2-3: {type: revolute}
""")


def gear_rack() -> None:
    """A pinion (20 mm pitch radius) drives a 50 mm gear and a rack: two couplings."""
    ex = Example("gear_rack", "quaternion", 6)
    ex.joint(1, 2, frame_at([0, 0, 0], [0, 0, 1], [1, 0, 0]))
    ex.joint(1, 3, frame_at([70, 0, 0], [0, 0, 1], [1, 0, 0]))
    ex.joint(1, 4, frame_at([0, -20, 0], [1, 0, 0], [0, 0, 1]))
    ex.frame(4, "tip", frame_at([60, -26, 0], [1, 0, 0], [0, 0, 1]))
    ex.frame(3, "marker", frame_at([120, 0, 6], [0, 0, 1], [1, 0, 0]))
    ex.box("housing", [35, 0, -12], [160, 120, 6], STEEL)
    ex.rod("pinion", [0, 0, -5], [0, 0, 5], 20, STEEL)
    ex.rod("gear", [70, 0, -5], [70, 0, 5], 50, STEEL)
    ex.box("rack", [0, -26, 0], [120, 12, 10], STEEL)
    ex.write("""
# A pinion (pitch radius 20 mm) meshes with a 50 mm gear and with a rack below it: the gear
# and the rack follow the pinion, so the mechanism has one coordinate.
name: gear_rack
units: {length: mm, angle: deg, mass: kg}
links:
  1: housing
  2: pinion
  3: gear
  4: rack
joints:
  1-2: {type: revolute, limits: [-180, 180], velocity: 360, effort: 5}
  1-3: {type: revolute}
  1-4: {type: prismatic}
couplings:
  - {follower: q_1_3, leader: q_1_2, radii: [20, 50]}   # meshing gears: -20/50
  - {follower: q_1_4, leader: q_1_2, pitch: 125.66370614359172}   # rack: 2 pi 20 mm a turn
""")


def camera_rig() -> None:
    """A camera dolly: planar cart, telescoping mast (cylindrical), ball head (spherical).
    Its spec is a Python class, the paper's format."""
    ex = Example("camera_rig", "quaternion", 6)
    ex.joint(1, 2, frame_at([0, 0, 0], [0, 0, 1], [1, 0, 0]))
    ex.joint(2, 3, frame_at([100, 0, 250], [0, 0, 1], [1, 0, 0]), offset_deg=45)
    ex.joint(3, 4, frame_at([100, 0, 1500], [0, 0, 1], [1, 0, 0]))
    ex.frame(4, "camera", frame_at([180, 0, 1560], [1, 0, 0], [0, -1, 0]))
    ex.box("floor", [0, 0, -10], [2000, 2000, 20])
    ex.box("cart", [0, 0, 125], [600, 400, 250])
    ex.rod("mast", [100, 0, 250], [100, 0, 1500], 30)
    ex.box("head", [150, 0, 1540], [160, 100, 80])
    ex.write(
        '''
"""Camera dolly: a cart rolling on the floor, a telescoping mast, a ball head."""

import cad2sim


class CameraRig(cad2sim.MechanismSpec):
    name = "camera_rig"
    units = {"length": "mm", "angle": "deg", "mass": "kg"}
    links = {1: "floor", 2: "cart", 3: "mast", 4: "head"}
    joints = {
        # cart on the floor: x, y in mm, heading in deg
        (1, 2): {"type": "planar", "limits": [(-3000, 3000), (-3000, 3000), None]},
        # mast: turns freely, telescopes 0..600 mm
        (2, 3): {"type": "cylindrical", "limits": [None, (0, 600)]},
        # ball head: pan, tilt, roll
        (3, 4): {"type": "spherical", "limits": [(-180, 180), (-60, 60), (-30, 30)]},
    }
''',
        spec_file="mechanism.py",
    )


def circles(p, r, q, s, side):
    """Intersection of circles (p, r) and (q, s) in a plane (2D), on ``side`` of p -> q."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    d = np.linalg.norm(q - p)
    along = (r**2 - s**2 + d**2) / (2 * d)
    unit = (q - p) / d
    return p + along * unit + side * math.sqrt(r**2 - along**2) * np.array([-unit[1], unit[0]])


def fourbar() -> None:
    """Crank-rocker four-bar in a vertical plane (axes along y), one axis drawn reversed."""
    ex = Example("fourbar", "quaternion", 12)
    to3 = lambda p: np.array([p[0], 0.0, p[1]])  # noqa: E731 - plane (x, z) -> space
    A, D = np.array([100.0, 200.0]), np.array([500.0, 200.0])  # ground pivots, 400 mm apart
    B = A + 100 * np.array([math.cos(math.radians(60)), math.sin(math.radians(60))])
    C = circles(B, 350, D, 300, 1.0)  # coupler 350 mm, rocker 300 mm, the upper assembly
    y = [0, 1, 0]
    ex.joint(1, 2, frame_at(to3(A), y, [1, 0, 0]), offset_deg=60)
    ex.joint(2, 3, frame_at(to3(B), y, [0, 0, 1]), offset_deg=-20)
    ex.joint(3, 4, frame_at(to3(C), y, [1, 0, 0]), offset_deg=35)
    ex.joint(1, 4, frame_at(to3(D), [0, -1, 0], [0, 0, 1]), offset_deg=10)  # axis drawn along -y
    tracer = B + 0.5 * (C - B) + 80 * np.array([-(C - B)[1], (C - B)[0]]) / 350
    ex.frame(3, "tracer", frame_at(to3(tracer), y, [1, 0, 0]))
    ex.frame(4, "output", frame_at(to3(D + 0.5 * (C - D)), y, to3(C - D)))
    ex.box("ground", [300, 0, 100], [600, 60, 40], STEEL)
    ex.rod("crank", to3(A), to3(B), 12)
    ex.rod("coupler", to3(B), to3(C), 10)
    ex.rod("rocker", to3(D), to3(C), 12)
    ex.write("""
# Crank-rocker four-bar (Grashof: 100 + 400 <= 350 + 300), in the vertical x-z plane.
name: fourbar
units: {length: mm, angle: deg, mass: kg}
links: {1: ground, 2: crank, 3: coupler, 4: rocker}
joints:
  1-2: {type: revolute, velocity: 360, effort: 20}   # the crank turns fully
  2-3: {type: revolute}
  3-4: {type: revolute}
  1-4: {type: revolute}
tree: [1-2, 2-3, 1-4]      # 3-4 is the cut joint
substructures:
  - name: linkage
    joints: [1-2, 2-3, 3-4, 1-4]
    inputs: [q_1_2]
    solver: auto           # or: fourbar (the closed form)
""")


def slider_crank() -> None:
    """Single-cylinder engine: crank 50 mm, connecting rod 180 mm, piston on a vertical bore."""
    ex = Example("slider_crank", "matrix", 12)
    x = [1, 0, 0]
    crank_angle = math.radians(30)  # drawn 30 deg after top dead centre
    B = np.array([0.0, 50 * math.sin(crank_angle), 50 * math.cos(crank_angle)])
    C = np.array([0.0, 0.0, B[2] + math.sqrt(180**2 - B[1] ** 2)])
    ex.joint(1, 2, frame_at([0, 0, 0], x, [0, 0, 1]), offset_deg=0)
    ex.joint(2, 3, frame_at(B, x, [0, 1, 0]), offset_deg=45)
    ex.joint(3, 4, frame_at(C, x, [0, 0, 1]), offset_deg=-30)
    ex.joint(1, 4, frame_at(C, [0, 0, 1], [1, 0, 0]), offset_deg=0)  # the bore, up
    ex.frame(4, "crown", frame_at(C + [0, 0, 40], [0, 0, 1], [1, 0, 0]))
    ex.frame(2, "counterweight", frame_at(-0.6 * B, x, [0, 0, 1]))
    ex.box("block", [0, 0, -60], [120, 200, 40], STEEL)
    ex.rod("crank", [-20, 0, 0], [-20, B[1], B[2]], 15, STEEL)
    ex.rod("rod", B, C, 8, STEEL)
    ex.rod("piston", C - [0, 0, 20], C + [0, 0, 40], 42)
    ex.write(
        """
# Single-cylinder engine: 50 mm crank throw, 180 mm connecting rod, vertical bore.
name: slider_crank
units: {length: mm, angle: deg, mass: kg}
links: {1: block, 2: crank, 3: rod, 4: piston}
joints:
  1-2: {type: revolute, velocity: 36000}
  2-3: {type: revolute}
  3-4: {type: revolute}
  1-4: {type: prismatic, limits: [-120, 20]}
tree: [1-2, 2-3, 1-4]
substructures:
  - {name: engine, joints: [1-2, 2-3, 3-4, 1-4], inputs: [q_1_2], solver: slider_crank}
""",
    )


def palletizer() -> None:
    """4-axis palletizing arm whose upper arm is a parallelogram carrying the wrist plate."""
    ex = Example("palletizer", "quaternion", 12)
    y = [0, 1, 0]
    S = np.array([250.0, 0, 700])  # shoulder on the turret
    E1 = S + [0, 0, 1100]  # elbow: the upper bar's pivot on the lower arm
    E2 = E1 + [-150, 0, -120]  # the parallel rod's pivot on the lower arm
    reach = np.array([1400.0, 0, 150])  # the upper arm, slightly rising
    W1, W2 = E1 + reach, E2 + reach  # wrist plate pivots
    flange = W1 + [150, 0, -300]
    ex.joint(1, 2, frame_at([0, 0, 250], [0, 0, 1], [1, 0, 0]), offset_deg=15)
    ex.joint(2, 3, frame_at(S, y, [0, 0, 1]), offset_deg=-90)
    ex.joint(3, 4, frame_at(E1, y, [1, 0, 0]), offset_deg=12)
    ex.joint(3, 6, frame_at(E2, y, [1, 0, 0]), offset_deg=-5)
    ex.joint(4, 5, frame_at(W1, y, [0, 0, -1]), offset_deg=33)
    ex.joint(5, 6, frame_at(W2, y, [0, 0, -1]), offset_deg=0)
    ex.joint(5, 7, frame_at(flange, [0, 0, -1], [1, 0, 0]), offset_deg=0)
    ex.frame(7, "tool", frame_at(flange + [0, 0, -250], [0, 0, -1], [1, 0, 0]))
    ex.rod("base", [0, 0, 0], [0, 0, 250], 300, STEEL)
    ex.box("turret", [150, 0, 450], [500, 400, 450], STEEL)
    ex.rod("lower_arm", S, E1, 90)
    ex.rod("upper_arm", E1, W1, 70)
    ex.box("wrist", (W1 + W2) / 2 + [40, 0, -100], [200, 160, 400])
    ex.rod("rod", E2, W2, 30, STEEL)
    ex.rod("flange", flange, flange + [0, 0, -250], 60)
    ex.write("""
# Palletizing arm (4 axes, 2.9 m reach class). The upper arm is a parallelogram (upper bar 3-4-5,
# parallel rod 3-6-5): whatever the upper arm does, the wrist plate keeps the lower arm's attitude.
name: palletizer
units: {length: mm, angle: deg, mass: kg}
links: {1: base, 2: turret, 3: lower_arm, 4: upper_arm, 5: wrist, 6: rod, 7: flange}
joints:
  1-2: {type: revolute, limits: [-180, 180], velocity: 105, effort: 9000}
  2-3: {type: revolute, limits: [-40, 40], velocity: 107, effort: 9000}
  3-4: {type: revolute, limits: [-45, 45], velocity: 114, effort: 7000}
  3-6: {type: revolute}
  4-5: {type: revolute}
  5-6: {type: revolute}
  5-7: {type: revolute, limits: [-350, 350], velocity: 292, effort: 1200}
tree: [1-2, 2-3, 3-4, 3-6, 4-5, 5-7]
substructures:
  - name: upper_arm
    joints: [3-4, 4-5, 5-6, 3-6]
    inputs: [q_3_4]
    solver: parallelogram
end_effectors: [F_7_tool]
""")


def palletizer_path() -> None:
    """A pick-and-place cycle of the palletizer, 100 Hz: minimum-jerk moves between waypoints
    (pick, lift, swing and turn the load, lower, place, back), for ``cad2sim torques``."""
    waypoints = [  # t [s], q_1_2, q_2_3, q_3_4, q_5_7 [deg]
        (0.0, 0, 15, -25, 0),
        (0.8, 0, 5, 5, 0),
        (2.6, 90, 0, 10, 180),
        (3.4, 90, 20, -30, 180),
        (4.0, 90, 20, -30, 180),
        (4.8, 90, 5, 5, 180),
        (6.6, 0, 15, -25, 0),
    ]
    times = np.arange(0, 660 + 1) / 100
    rows = []
    for t in times:
        k = min(max(i for i, w in enumerate(waypoints) if w[0] <= t + 1e-12), len(waypoints) - 2)
        (t0, *a), (t1, *b) = waypoints[k], waypoints[k + 1]
        s = (t - t0) / (t1 - t0)
        blend = 10 * s**3 - 15 * s**4 + 6 * s**5  # rest to rest, zero acceleration at the ends
        rows.append([t, *(x + (y - x) * blend for x, y in zip(a, b, strict=True))])
    lines = [
        "# pick-and-place cycle: pick, lift, swing 90 deg, lower, place, return",
        "t [s],q_1_2,q_2_3,q_3_4,q_5_7",
    ]
    lines += [",".join(f"{v:.10g}" for v in row) for row in rows]
    (HERE / "palletizer" / "pick_place.csv").write_text("\n".join(lines) + "\n")


def rssr() -> None:
    """Spatial RSSR linkage: a crank about z drives, through a rod with ball joints at both ends,
    a rocker about x; the rod's spin about its own axis is idle."""
    ex = Example("rssr", "quaternion", 12)
    A, D = np.zeros(3), np.array([180.0, 40.0, 60.0])
    S1 = 40 * np.array([math.cos(math.radians(30)), math.sin(math.radians(30)), 0.0])
    S2 = D + 90 * np.array([math.cos(math.radians(120)), 0.0, math.sin(math.radians(120))])
    rod = S2 - S1
    ex.joint(1, 2, frame_at(A, [0, 0, 1], [1, 0, 0]))
    # the first ball's x axis along the rod: its x rotation is the rod's (idle) spin
    ex.joint(2, 3, frame_at(S1, np.cross(rod, [0, 0, 1]), rod))
    ex.joint(3, 4, frame_at(S2, [0, 0, 1], [1, 0, 0]))
    ex.joint(1, 4, frame_at(D, [0, 1, 0], [1, 0, 0]), offset_deg=25)
    ex.frame(3, "mid", frame_at((S1 + S2) / 2, np.cross(rod, [0, 0, 1]), rod))
    ex.frame(4, "output", frame_at(D + 1.5 * (S2 - D), [0, 1, 0], S2 - D))
    ex.box("frame", [90, 20, -15], [260, 120, 30], STEEL)
    ex.rod("crank", A, S1, 10, STEEL)
    ex.rod("rod", S1, S2, 6, STEEL)
    ex.rod("rocker", D, D + 1.5 * (S2 - D), 9, STEEL)
    ex.write("""
# Spatial RSSR linkage, a spatial crank-rocker: crank (40 mm, about z) -> rod (172 mm) with a
# ball joint at each end -> rocker (90 mm, about y, offset 40 mm). The rod could spin about its
# own axis without moving anything: that idle motion is the first ball joint's x rotation (its
# x axis lies along the rod), held at zero.
name: rssr
units: {length: mm, angle: deg, mass: kg}
links: {1: frame, 2: crank, 3: rod, 4: rocker}
joints:
  1-2: {type: revolute}
  2-3: {type: spherical}
  3-4: {type: spherical}
  1-4: {type: revolute}
tree: [1-2, 2-3, 1-4]
substructures:
  - name: rssr
    joints: [1-2, 2-3, 3-4, 1-4]
    inputs: [q_1_2]
    idle: [q_2_3_3]
    solver: auto
""")


# 3-RRR planar parallel platform: base pivots on a 300 mm circle, legs 200 + 200 mm, platform
# pivots on an 80 mm circle.
RRR_BASE, RRR_PLATFORM, RRR_LEG = 300.0, 80.0, (200.0, 200.0)


def platform_3rrr() -> None:
    """3-RRR planar parallel platform: three legs, two cut joints, three inputs."""
    ex = Example("platform_3rrr", "quaternion", 12)
    z = [0, 0, 1]
    for leg in range(3):
        angle = math.radians(90 + 120 * leg)
        A = RRR_BASE * np.array([math.cos(angle), math.sin(angle)])
        C = RRR_PLATFORM * np.array([math.cos(angle), math.sin(angle)])
        B = circles(A, RRR_LEG[0], C, RRR_LEG[1], 1.0)
        proximal, distal = 2 + leg, 5 + leg
        ex.joint(1, proximal, frame_at([*A, 0], z, [1, 0, 0]), offset_deg=17 * leg)
        ex.joint(proximal, distal, frame_at([*B, 0], z, [*(B - A), 0]))
        ex.joint(distal, 8, frame_at([*C, 0], z, [1, 0, 0]), offset_deg=-25 * leg)
        ex.rod(f"proximal{leg + 1}", [*A, 0], [*B, 0], 12)
        ex.rod(f"distal{leg + 1}", [*B, 20], [*C, 20], 10)
    ex.frame(8, "center", frame_at([0, 0, 30], z, [1, 0, 0]))
    ex.box("base", [0, 0, -20], [700, 700, 20], STEEL)
    ex.rod("platform", [0, 0, 20], [0, 0, 30], RRR_PLATFORM + 15)
    ex.write("""
# 3-RRR planar parallel platform: base pivots on a 300 mm circle, legs 200 + 200 mm, platform
# pivots on an 80 mm circle. Three closed loops through the platform; the three base joints drive.
name: platform_3rrr
units: {length: mm, angle: deg, mass: kg}
links: {1: base, 2: proximal1, 3: proximal2, 4: proximal3, 5: distal1, 6: distal2, 7: distal3,
        8: platform}
joints:
  1-2: {type: revolute, limits: [-30, 30]}
  1-3: {type: revolute, limits: [-30, 30]}
  1-4: {type: revolute, limits: [-30, 30]}
  2-5: {type: revolute}
  3-6: {type: revolute}
  4-7: {type: revolute}
  5-8: {type: revolute}
  6-8: {type: revolute}
  7-8: {type: revolute}
tree: [1-2, 1-3, 1-4, 2-5, 3-6, 4-7, 5-8]   # 6-8 and 7-8 are cut joints
substructures:
  - name: platform
    joints: [1-2, 1-3, 1-4, 2-5, 3-6, 4-7, 5-8, 6-8, 7-8]
    inputs: [q_1_2, q_1_3, q_1_4]
    solver: auto
""")


def wiper() -> None:
    """Windscreen-wiper four-bar whose spec (mechanism.py) brings its own solver: a plugin."""
    ex = Example("wiper", "quaternion", 12)
    z = [0, 0, 1]
    A, D = np.array([0.0, 0.0]), np.array([450.0, 30.0])
    B = A + 60 * np.array([1.0, 0.0])
    C = circles(B, 430, D, 90, -1.0)
    ex.joint(1, 2, frame_at([*A, 0], z, [1, 0, 0]))
    ex.joint(2, 3, frame_at([*B, 10], z, [1, 0, 0]))
    ex.joint(3, 4, frame_at([*C, 10], z, [1, 0, 0]))
    ex.joint(1, 4, frame_at([*D, 10], z, [1, 0, 0]))
    ex.frame(4, "blade_tip", frame_at([*(D + [0, 500]), 40], z, [0, 1, 0]))
    ex.box("body", [225, 15, -20], [600, 150, 20], STEEL)
    ex.rod("motor_crank", [*A, 0], [*B, 0], 8)
    ex.rod("link", [*B, 10], [*C, 10], 6)
    ex.rod("arm", [*D, 10], [*(D + [0, 500]), 40], 8)
    ex.write(
        '''
"""Windscreen wiper drive: motor crank 60 mm, link 430 mm, wiper arm pivot 90 mm from the link.

The spec brings its own loop solver (the paper's plugin mechanism): WiperSolver is a closed form
written by the designer; cad2sim checks every answer it gives against the loop closure.
"""

import numpy as np

import cad2sim


class WiperSolver:
    """The rocker angle from the crank angle by intersecting two circles (the designer's own)."""

    name = "wiper_closed_form"

    def __init__(self, loop):
        anchor = {key: loop.frames[f"F_{key[0]}_{key[1]}_{key[1]}"][:2, 3]
                  for key in [(1, 2), (2, 3), (3, 4), (1, 4)]}
        self.A, self.B0, self.C0, self.D = (anchor[k] for k in [(1, 2), (2, 3), (3, 4), (1, 4)])
        self.link = np.linalg.norm(self.C0 - self.B0)
        self.arm = np.linalg.norm(self.C0 - self.D)
        self.passive = loop.passive  # q_1_4, q_2_3, q_3_4

    def solve(self, inputs):
        crank = inputs[:, 0]
        c, s = np.cos(crank), np.sin(crank)
        r = self.B0 - self.A
        B = self.A + np.column_stack([c * r[0] - s * r[1], s * r[0] + c * r[1]])
        d_vec = self.D - B
        d = np.linalg.norm(d_vec, axis=1)
        along = (self.link**2 - self.arm**2 + d**2) / (2 * d)
        height = np.sqrt(self.link**2 - along**2)
        unit = d_vec / d[:, None]
        C = B + along[:, None] * unit - height[:, None] * np.column_stack([-unit[:, 1], unit[:, 0]])
        angle = lambda v: np.arctan2(v[..., 1], v[..., 0])  # noqa: E731
        rocker = angle(C - self.D) - angle(self.C0 - self.D)
        coupler = angle(C - B) - angle(self.C0 - self.B0)
        values = {"q_1_4": rocker, "q_2_3": coupler - crank, "q_3_4": rocker - coupler}
        return np.column_stack([values[name] for name in self.passive])


class Wiper(cad2sim.MechanismSpec):
    name = "wiper"
    units = {"length": "mm", "angle": "deg", "mass": "kg"}
    links = {1: "body", 2: "motor_crank", 3: "link", 4: "arm"}
    joints = {
        (1, 2): {"type": "revolute", "velocity": 270},
        (2, 3): {"type": "revolute"},
        (3, 4): {"type": "revolute"},
        (1, 4): {"type": "revolute"},
    }
    tree = [(1, 2), (2, 3), (1, 4)]
    substructures = [
        {"name": "drive", "joints": [(1, 2), (2, 3), (3, 4), (1, 4)], "inputs": ["q_1_2"],
         "solver": WiperSolver},
    ]
''',
        spec_file="mechanism.py",
    )


if __name__ == "__main__":
    examples = (
        planar_2r,
        scara,
        arm_6r,
        arm_7dof,
        screw_jack,
        gear_rack,
        camera_rig,
        fourbar,
        slider_crank,
        palletizer,
        palletizer_path,
        platform_3rrr,
        wiper,
        rssr,
    )
    for make in examples:
        make()
        print(f"wrote examples/{make.__name__}")
