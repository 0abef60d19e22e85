"""Closed loops: the auto solver against closed forms, closure, branches, failures, plugins,
Jacobians, and the 3-RRR platform against its inverse kinematics."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest

import cad2sim
from cad2sim.kinematics.loops.closed_form import FourBar, Parallelogram, SliderCrank
from cad2sim.kinematics.loops.numeric import AutoSolver
from conftest import EXAMPLES, assert_poses_close

DEG = math.pi / 180


def loop_of(mech: cad2sim.Mechanism, index: int = 0):
    return mech.loop(mech.model.substructures[index].name)


def wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


@pytest.mark.parametrize(
    ("example", "closed_form", "sweep"),
    [
        ("fourbar", FourBar, (-4 * math.pi, 4 * math.pi)),  # two turns either way
        ("slider_crank", SliderCrank, (-4 * math.pi, 4 * math.pi)),
        ("palletizer", Parallelogram, (-45 * DEG, 45 * DEG)),
        ("wiper", FourBar, (-2 * math.pi, 2 * math.pi)),
    ],
)
def test_auto_matches_closed_form_over_a_full_sweep(example, closed_form, sweep):
    loop = loop_of(cad2sim.load(EXAMPLES / example))
    u = np.linspace(*sweep, 4001)[:, None]
    auto = AutoSolver(loop).solve(u)
    exact = closed_form(loop).solve(u)
    assert np.isfinite(auto).all() and np.isfinite(exact).all()
    np.testing.assert_allclose(wrap(auto - exact), 0, atol=5e-12)
    # continuity: no branch jump between neighbouring inputs (step 0.36 deg or less)
    assert np.abs(np.diff(auto, axis=0)).max() < 10 * (u[1, 0] - u[0, 0])


@pytest.mark.parametrize(
    "example", ["fourbar", "slider_crank", "palletizer", "platform_3rrr", "wiper", "rssr"]
)
def test_every_cut_joint_closes(example, rng):
    mech = cad2sim.load(EXAMPLES / example)
    lower = np.where(np.isfinite(mech.limits[:, 0]), mech.limits[:, 0], -math.pi)
    upper = np.where(np.isfinite(mech.limits[:, 1]), mech.limits[:, 1], math.pi)
    scale = 0.1 if example == "platform_3rrr" else 1.0  # its workspace is a small part of the box
    q = rng.uniform(lower * scale, upper * scale, (300, mech.dof))
    full = mech.solve(q)
    for loop in (mech.loop(s.name) for s in mech.model.substructures):
        x = full[:, [mech.variables.index(v) for v in loop.variables]]
        residual = loop.residual(x).reshape(len(q), -1, 2, 3)
        assert np.abs(residual).max() < 1e-12
    # and by the frames themselves: each cut joint's two frames share origin and z axis
    poses = mech.fk(q)
    for key in mech.model.cut_joints:
        a, b = (mech.model.joint[key].frame(k) for k in key)
        np.testing.assert_allclose(poses[a][:, :3, 3], poses[b][:, :3, 3], atol=1e-12)
        if mech.model.joint[key].type != "spherical":  # a ball turns freely about its centre
            np.testing.assert_allclose(poses[a][:, :3, 2], poses[b][:, :3, 2], atol=1e-12)


def test_coordinates_and_variables():
    mech = cad2sim.load(EXAMPLES / "palletizer")
    assert mech.coordinates == ["q_1_2", "q_2_3", "q_3_4", "q_5_7"]
    assert mech.variables == ["q_1_2", "q_2_3", "q_3_4", "q_3_6", "q_4_5", "q_5_6", "q_5_7"]
    q = np.array([0.1, 0.2, -0.3, 0.4])
    full = mech.solve(q)
    np.testing.assert_allclose(full[[0, 1, 2, 6]], q)
    # a parallelogram: the rod turns with the upper bar, the wrist plate against it
    np.testing.assert_allclose(full[[3, 4, 5]], [-0.3, 0.3, -0.3], atol=1e-12)
    assert set(mech.fk(q)) == set(mech.frames)  # loop-internal links' frames included


def test_batch_equals_single(rng):
    mech = cad2sim.load(EXAMPLES / "fourbar")
    q = rng.uniform(-math.pi, math.pi, (20, 1))
    batch = mech.fk(q)
    for n in range(len(q)):
        single = mech.fk(q[n])
        for name in batch:
            np.testing.assert_allclose(single[name], batch[name][n], atol=1e-13)


# --- a four-bar built in the test, to make ranges and branches on purpose -------------------


def planar_fourbar(
    crank: float,
    coupler: float,
    rocker: float,
    ground: float,
    angle: float,
    side: float = 1.0,
    solver: str = "auto",
) -> cad2sim.Mechanism:
    """A four-bar in the x-y plane (m), drawn with its crank at ``angle`` on branch ``side``."""
    A, D = np.zeros(2), np.array([ground, 0.0])
    B = crank * np.array([math.cos(angle), math.sin(angle)])
    d = np.linalg.norm(D - B)
    along = (coupler**2 - rocker**2 + d**2) / (2 * d)
    unit = (D - B) / d
    C = B + along * unit + side * math.sqrt(coupler**2 - along**2) * np.array([-unit[1], unit[0]])
    frames = {}
    for key, p in (((1, 2), A), ((2, 3), B), ((3, 4), C), ((1, 4), D)):
        T = np.eye(4)
        T[:2, 3] = p
        frames[f"F_{key[0]}_{key[1]}_{key[0]}"] = frames[f"F_{key[0]}_{key[1]}_{key[1]}"] = T
    spec = {
        "name": "fourbar",
        "links": {1: "ground", 2: "crank", 3: "coupler", 4: "rocker"},
        "joints": {k: {"type": "revolute"} for k in ("1-2", "2-3", "3-4", "1-4")},
        "tree": ["1-2", "2-3", "1-4"],
        "substructures": [
            {
                "name": "leg",
                "joints": ["1-2", "2-3", "3-4", "1-4"],
                "inputs": ["q_1_2"],
                "solver": solver,
            }
        ],
    }
    return cad2sim.build(spec, frames)


def rocker_angle(mech: cad2sim.Mechanism, q: np.ndarray) -> np.ndarray:
    return mech.solve(q[:, None], on_failure="nan")[:, mech.variables.index("q_1_4")]


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_the_cad_branch_is_kept(side):
    """The same linkage drawn open or crossed: each stays on the branch it was drawn in."""
    mech = planar_fourbar(0.1, 0.35, 0.3, 0.4, math.radians(60), side)
    exact = planar_fourbar(0.1, 0.35, 0.3, 0.4, math.radians(60), side, solver="fourbar")
    u = np.linspace(-math.pi, math.pi, 721)
    np.testing.assert_allclose(rocker_angle(mech, u), rocker_angle(exact, u), atol=1e-11)
    other = planar_fourbar(0.1, 0.35, 0.3, 0.4, math.radians(60), -side)
    assert np.abs(wrap(rocker_angle(mech, u) - rocker_angle(other, u))).max() > 0.5


def test_unreachable_input_raises_and_nan_marks_it():
    # a triple rocker (not Grashof), drawn with its input link at 60 deg: pointing away from the
    # rocker (180 deg, so q_1_2 = 120 deg) it cannot reach (0.28 + 0.4 > 0.35 + 0.3)
    mech = planar_fourbar(0.28, 0.35, 0.3, 0.4, math.radians(60))
    away = math.radians(120)
    with pytest.raises(
        cad2sim.AssemblyError,
        match=r"substructure leg cannot be assembled "
        r"\(auto solver\) at q_1_2 = 2\.0944 rad: "
        r"cut joint 3-4 left open by",
    ):
        mech.solve([away])
    marked = mech.solve(np.array([[0.0], [away], [0.2]]), on_failure="nan")
    assert np.isnan(marked[1, 1:]).all() and np.isfinite(marked[[0, 2]]).all()
    poses = mech.fk(np.array([[0.0], [away]]), on_failure="nan")
    assert np.isnan(poses["F_3_4_4"][1, :3]).all() and np.isfinite(poses["F_3_4_4"][0]).all()
    exact = planar_fourbar(0.28, 0.35, 0.3, 0.4, math.radians(60), solver="fourbar")
    with pytest.raises(cad2sim.AssemblyError, match=r"\(fourbar solver\).*no solution found"):
        exact.solve([away])


def test_the_reachable_range_matches_the_closed_form():
    mech = planar_fourbar(0.28, 0.35, 0.3, 0.4, math.radians(60))
    exact = planar_fourbar(0.28, 0.35, 0.3, 0.4, math.radians(60), solver="fourbar")
    u = np.linspace(-math.pi, math.pi, 2001)
    auto, reference = rocker_angle(mech, u), rocker_angle(exact, u)
    reachable = np.isfinite(reference)
    assert 0.2 < reachable.mean() < 0.9
    # within the range both agree; a sliver at the dead points may be left to the closed form
    both = np.isfinite(auto)
    assert (both <= reachable).all() and both.sum() >= reachable.sum() - 4
    # the rocker angle is ill-conditioned at the dead points (infinite slope): a loop closed to
    # 1e-12 m may leave 1e-6 rad there
    ends = _range_ends(u, reachable)
    near_end = np.min(np.abs(u[:, None] - ends[None]), axis=1) < math.radians(1)
    np.testing.assert_allclose(auto[both & ~near_end], reference[both & ~near_end], atol=1e-9)
    np.testing.assert_allclose(auto[both & near_end], reference[both & near_end], atol=1e-5)


def _range_ends(u: np.ndarray, reachable: np.ndarray) -> np.ndarray:
    """Inputs where reachability switches: the dead points."""
    switch = np.flatnonzero(np.diff(reachable.astype(int)))
    return np.concatenate([u[switch], u[switch + 1]])


# --- plugins ----------------------------------------------------------------------------------


def test_plugin_from_mechanism_py_end_to_end():
    mech = cad2sim.load(EXAMPLES / "wiper")
    assert mech.model.substructures[0].solver.__name__ == "WiperSolver"
    u = np.linspace(-math.pi, math.pi, 361)[:, None]
    reference = FourBar(loop_of(mech)).solve(u)
    np.testing.assert_allclose(wrap(mech.solve(u)[:, 1:] - reference), 0, atol=1e-12)
    assert np.isfinite(mech.fk(u)["F_4_blade_tip"]).all()


def test_plugin_module_next_to_the_spec(tmp_path):
    folder = tmp_path / "fourbar"
    shutil.copytree(EXAMPLES / "fourbar", folder)
    (folder / "my_solvers.py").write_text(
        "from cad2sim.kinematics.loops.closed_form import FourBar\n\n"
        "class Mine(FourBar):\n    name = 'mine'\n\n"
        "class Wrong:\n    name = 'wrong'\n"
        "    def __init__(self, loop):\n        self.m = len(loop.passive)\n"
        "    def solve(self, inputs):\n        import numpy as np\n"
        "        return np.full((len(inputs), self.m), 0.3)\n"
    )
    spec = (folder / "mechanism.yaml").read_text()
    (folder / "mechanism.yaml").write_text(spec.replace("solver: auto", "solver: my_solvers:Mine"))
    with pytest.raises(cad2sim.ModelError, match=r"my_solvers\.py in the model folder.*--trust"):
        cad2sim.load(folder)  # a YAML spec never runs code unless the model is trusted
    mech = cad2sim.load(folder, trust=True)
    auto = cad2sim.load(EXAMPLES / "fourbar")
    np.testing.assert_allclose(wrap(mech.solve([1.0]) - auto.solve([1.0])), 0, atol=1e-12)
    (folder / "mechanism.yaml").write_text(spec.replace("solver: auto", "solver: my_solvers:Wrong"))
    with pytest.raises(
        cad2sim.AssemblyError,
        match=r"plugin solver wrong returned passive "
        r"variables that do not close the loop at "
        r"q_1_2 = 57\.2958 deg: cut joint 3-4 "
        r"left open by",
    ):
        cad2sim.load(folder, trust=True).solve([1.0])


# --- Jacobians --------------------------------------------------------------------------------


def finite_difference_jacobian(mech, q, frame, h=1e-6):
    J = np.zeros((6, mech.dof))
    R = mech.fk(q, frames=[frame])[frame][:3, :3]
    for k in range(mech.dof):
        dq = np.zeros(mech.dof)
        dq[k] = h
        plus, minus = mech.fk(q + dq, frames=[frame])[frame], mech.fk(q - dq, frames=[frame])[frame]
        J[:3, k] = (plus[:3, 3] - minus[:3, 3]) / (2 * h)
        W = (plus[:3, :3] - minus[:3, :3]) / (2 * h) @ R.T  # the angular velocity, skew
        J[3:, k] = [W[2, 1], W[0, 2], W[1, 0]]
    return J


@pytest.mark.parametrize(
    ("example", "frame", "q"),
    [
        ("fourbar", "F_3_tracer", [1.1]),
        ("slider_crank", "F_4_crown", [0.7]),
        ("palletizer", "F_7_tool", [0.3, -0.2, 0.4, 1.0]),
        ("platform_3rrr", "F_8_center", [0.05, -0.04, 0.02]),
        ("arm_6r", "F_7_tool", [0.1, -0.5, 0.4, 1.0, -0.6, 2.0]),
        ("camera_rig", "F_4_camera", [0.3, -0.2, 0.5, 0.7, 0.1, 0.4, -0.3, 0.2]),
        ("rssr", "F_4_output", [1.3]),
    ],
)
def test_jacobian_against_finite_differences(example, frame, q):
    mech = cad2sim.load(EXAMPLES / example)
    q = np.array(q)
    np.testing.assert_allclose(
        mech.jacobian(q, frame), finite_difference_jacobian(mech, q, frame), atol=2e-8
    )
    batch = mech.jacobian(np.stack([q, q * 0.5]), frame)
    np.testing.assert_allclose(batch[0], mech.jacobian(q, frame), atol=1e-14)


# --- the 3-RRR platform against its inverse kinematics -------------------------------------


def test_platform_3rrr_against_inverse_kinematics(rng):
    mech = cad2sim.load(EXAMPLES / "platform_3rrr")
    base, platform, (proximal, distal) = 0.300, 0.080, (0.200, 0.200)
    for _ in range(40):
        x, y, phi = rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02), rng.uniform(-0.1, 0.1)
        inputs = []
        for leg in range(3):
            angle = math.radians(90 + 120 * leg)
            A = base * np.array([math.cos(angle), math.sin(angle)])
            C0 = platform * np.array([math.cos(angle), math.sin(angle)])
            C = np.array([x, y]) + platform * np.array(
                [math.cos(angle + phi), math.sin(angle + phi)]
            )

            def elbow(c, A=A):
                d = np.linalg.norm(c - A)
                along = (proximal**2 - distal**2 + d**2) / (2 * d)
                unit = (c - A) / d
                return (
                    A
                    + along * unit
                    + math.sqrt(proximal**2 - along**2) * np.array([-unit[1], unit[0]])
                )

            B0, B = elbow(C0), elbow(C)
            inputs.append(math.atan2(*(B - A)[::-1]) - math.atan2(*(B0 - A)[::-1]))
        pose = mech.fk(np.array(inputs), frames=["F_8_center"])["F_8_center"]
        expected = np.eye(4)
        expected[:2, :2] = [[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]]
        expected[:3, 3] = [x, y, 0.030]
        assert_poses_close(pose, expected, position=1e-12, rotation=1e-12)


def test_rssr_spatial_loop_against_its_closed_form():
    """The spatial RSSR: the rocker pin S2 = D + R(cos φ, 0, sin φ) must stay one rod length
    from the crank pin S1(θ): A cos φ + B sin φ = C, solved here on the CAD's branch."""
    mech = cad2sim.load(EXAMPLES / "rssr")
    assert mech.coordinates == ["q_1_2"]
    D, R, r = np.array([0.180, 0.040, 0.060]), 0.090, 0.040
    S1_0 = r * np.array([np.cos(np.radians(30)), np.sin(np.radians(30)), 0])
    phi_0 = np.radians(120)
    length = np.linalg.norm(D + R * np.array([np.cos(phi_0), 0, np.sin(phi_0)]) - S1_0)
    theta = np.linspace(-np.pi, np.pi, 181)
    full = mech.solve(theta[:, None])
    assert np.all(full[:, mech.variables.index("q_2_3_3")] == 0)  # the idle spin, held
    output = mech.fk(theta[:, None], frames=["F_4_output"])["F_4_output"][:, :3, 3]
    for k, t in enumerate(theta):
        S1 = r * np.array([np.cos(np.radians(30) + t), np.sin(np.radians(30) + t), 0])
        w = D - S1
        A, B = 2 * R * w[0], 2 * R * w[2]
        C = length**2 - w @ w - R**2
        base = np.arctan2(B, A)
        spread = np.arccos(np.clip(C / np.hypot(A, B), -1, 1))
        candidates = [base + spread, base - spread]
        phi = min(
            candidates,
            key=lambda p: (
                abs(wrap(np.array(p - phi_0))) if k == 0 else abs(wrap(np.array(p - previous)))
            ),
        )
        previous = phi
        expected = D + 1.5 * R * np.array([np.cos(phi), 0, np.sin(phi)])
        np.testing.assert_allclose(output[k], expected, atol=1e-9)
