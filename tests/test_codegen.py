"""Generated C kinematics, compiled with the system compiler, agree with the numpy path."""

from __future__ import annotations

import ctypes
import dataclasses
import math
import shutil
import subprocess

import numpy as np
import pytest

import cad2sim
from cad2sim.codegen import write_c
from cad2sim.ground.errors import ExportError
from conftest import EXAMPLE_NAMES, EXAMPLES, assert_matches_golden

GOLDEN = EXAMPLES.parent / "tests" / "golden"

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler (gcc)")
LOOPS_NOT_GENERATED: set[str] = set()  # every example's loops are generated
NEWTON = {"rssr", "v4_engine", "platform_3rrr"}  # no closed form: Newton's method in the C
# Newton stops at a 1e-13 residual in C and in numpy alike, each from its own iterates (the
# homotopy steps per configuration in C, per batch in numpy): poses agree to 1e-12, derivatives
# through the implicit function theorem, amplified near the platform's singular poses, to 1e-10
NEWTON_JACOBIAN = 1e-10
GENERATED = [e for e in EXAMPLE_NAMES if e not in LOOPS_NOT_GENERATED]


def compiled(mech, folder):
    write_c(mech, folder)
    return built(folder, mech.name.lower())


def built(folder, name):
    """The generated source in ``folder``, compiled as strictly as users may compile it."""
    library = folder / f"lib{name}.so"
    run = subprocess.run(
        [
            "gcc",
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-pedantic",
            "-Werror",
            "-O2",
            "-shared",
            "-fPIC",
            "-o",
            str(library),
            str(folder / f"{name}_kinematics.c"),
            "-lm",
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    lib = ctypes.CDLL(str(library))
    return lib, name


@pytest.mark.parametrize("example", GENERATED)
def test_generated_c_matches_the_numpy_fk_and_jacobian(example, tmp_path, rng):
    mech = cad2sim.load(EXAMPLES / example)
    lib, name = compiled(mech, tmp_path)
    frames = mech.frames
    Q = mech.sample(1000, rng)  # assemblable configurations within the limits
    reference = mech.fk(Q)
    T = np.zeros((len(frames), 16))
    fk = getattr(lib, f"{name}_fk")
    for n in range(len(Q)):
        q = np.ascontiguousarray(Q[n])
        assert fk(q.ctypes.data_as(ctypes.c_void_p), T.ctypes.data_as(ctypes.c_void_p)) == 0
        for k, frame in enumerate(frames):
            np.testing.assert_allclose(T[k].reshape(4, 4), reference[frame][n], rtol=0, atol=1e-12)
    jacobian = getattr(lib, f"{name}_jacobian")
    J = np.zeros(6 * mech.dof)
    for k, frame in enumerate(frames):
        expected = mech.jacobian(Q[:50], frame)
        for n in range(50):
            q = np.ascontiguousarray(Q[n])
            jacobian(q.ctypes.data_as(ctypes.c_void_p), k, J.ctypes.data_as(ctypes.c_void_p))
            atol = NEWTON_JACOBIAN if example in NEWTON else 1e-12
            np.testing.assert_allclose(J.reshape(6, mech.dof), expected[n], rtol=0, atol=atol)


def test_the_header_names_coordinates_frames_and_limits(tmp_path):
    mech = cad2sim.load(EXAMPLES / "scara")
    lib, _ = compiled(mech, tmp_path)
    header = (tmp_path / "scara_kinematics.h").read_text()
    assert f"#define SCARA_DOF {mech.dof}" in header
    assert f"#define SCARA_NFRAMES {len(mech.frames)}" in header
    names = (ctypes.c_char_p * mech.dof).in_dll(lib, "scara_coordinate_names")
    assert [n.decode() for n in names] == mech.coordinates
    limits = np.ctypeslib.as_array((ctypes.c_double * (2 * mech.dof)).in_dll(lib, "scara_limits"))
    np.testing.assert_allclose(limits.reshape(-1, 2), mech.limits)


def test_generation_is_deterministic_and_golden(tmp_path):
    """The generated scara files: the same twice, and the golden copies (the version in the
    comments masked), so that unintended changes show up in review."""
    mech = cad2sim.load(EXAMPLES / "scara")
    write_c(mech, tmp_path / "a")
    write_c(mech, tmp_path / "b")
    for file in ("scara_kinematics.c", "scara_kinematics.h"):
        text = (tmp_path / "a" / file).read_text()
        assert text == (tmp_path / "b" / file).read_text()
        text = text.replace(f"cad2sim {cad2sim.__version__}", "cad2sim VERSION")
        assert_matches_golden(text, GOLDEN / file)


def test_loops_the_generator_cannot_solve_are_refused_by_name(tmp_path):
    """A loop without a closed form solved by a plugin of the user's (Python code) is not
    generated: the C would not be the solver the model names."""
    from dataclasses import replace

    from cad2sim.mechanism import Mechanism

    class Mine:
        def __init__(self, view):
            self.view = view

        def solve(self, inputs):
            return np.zeros((len(inputs), len(self.view.passive)))

    reference = cad2sim.load(EXAMPLES / "rssr")
    sub = reference.model.substructures[0]
    mine = replace(sub, solver="mine", solver_class=Mine)
    model = replace(reference.model, substructures=(mine,))
    with pytest.raises(ExportError, match=r"substructure rssr has no closed form .* its solver"):
        write_c(Mechanism(model), tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_newton_in_c_fails_exactly_where_numpy_cannot_assemble(tmp_path):
    """A four-bar whose crank cannot turn all the way round, solved by Newton's method in the C
    (its closed form set aside): over a whole turn of the input the C returns 1 with NaN poses
    exactly where numpy's auto solver cannot assemble it, and numpy's poses elsewhere."""
    from cad2sim.codegen import header
    from cad2sim.codegen.c_newton import numeric_loop
    from cad2sim.codegen.c_source import source
    from test_loops import planar_fourbar

    mech = planar_fourbar(0.3, 0.2, 0.3, 0.35, 0.4)  # a triple rocker: a gap in the crank's turn
    (sub,) = mech.model.substructures
    frames, name = mech.frames, "rocker"
    (tmp_path / f"{name}_kinematics.h").write_text(header(mech, frames, name))
    plans = {sub.name: numeric_loop(mech, sub)}
    (tmp_path / f"{name}_kinematics.c").write_text(source(mech, frames, name, plans))
    lib, _ = built(tmp_path, name)
    Q = np.linspace(-np.pi, np.pi, 721)[:, None]
    reference = mech.fk(Q, on_failure="nan")
    unreachable = np.isnan(reference[frames[-1]]).any(axis=(1, 2))
    assert 50 < unreachable.sum() < 650  # both kinds of input are in the sweep
    T = np.zeros((len(frames), 16))
    fk = getattr(lib, f"{name}_fk")
    for n in range(len(Q)):
        q = np.ascontiguousarray(Q[n])
        failed = fk(q.ctypes.data_as(ctypes.c_void_p), T.ctypes.data_as(ctypes.c_void_p))
        assert failed == int(unreachable[n]), Q[n]
        for k, frame in enumerate(frames):
            np.testing.assert_allclose(T[k].reshape(4, 4), reference[frame][n], atol=1e-12)


CPP_MAIN = """
#include <cstdio>
#include "{name}_kinematics.hpp"
int main() {{
    {name}::Configuration q;
    std::array<{name}::Pose, {name}::{upper}_NFRAMES> T;
    std::array<double, 6 * {name}::{upper}_DOF> J;
    while (true) {{
        for (auto &value : q) if (std::scanf("%lf", &value) != 1) return 0;
        int failed = {name}::fk(q, T) | {name}::jacobian(q, {name}::{upper}_NFRAMES - 1, J);
        std::printf("%d", failed);
        for (const auto &pose : T) for (double x : pose) std::printf(" %.17g", x);
        for (double x : J) std::printf(" %.17g", x);
        std::printf("\\n");
    }}
}}
"""


@pytest.mark.skipif(shutil.which("g++") is None, reason="no C++ compiler (g++)")
def built_cpp(folder):
    """``folder/main.cpp`` compiled as strictly as users may compile the header-only C++."""
    run = subprocess.run(
        ["g++", "-std=c++17", "-Wall", "-Wextra", "-pedantic", "-Werror", "-O2", "-I", str(folder)]
        + ["-o", str(folder / "main"), str(folder / "main.cpp")],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr


@pytest.mark.parametrize("example", ["arm_7dof", "fourbar", "camera_rig", "platform_3rrr"])
def test_the_header_only_cpp_matches_the_numpy_path(example, tmp_path, rng):
    mech = cad2sim.load(EXAMPLES / example)
    write_c(mech, tmp_path, lang="cpp")
    name = mech.name.lower()
    (tmp_path / "main.cpp").write_text(CPP_MAIN.format(name=name, upper=name.upper()))
    built_cpp(tmp_path)
    Q = mech.sample(200, rng)
    text = "\n".join(" ".join(f"{v:.17g}" for v in q) for q in Q)
    result = subprocess.run([str(tmp_path / "main")], input=text, capture_output=True, text=True)
    rows = np.array([[float(x) for x in line.split()] for line in result.stdout.splitlines()])
    assert rows.shape[0] == len(Q) and (rows[:, 0] == 0).all()
    frames = mech.frames
    reference = mech.fk(Q)
    for k, frame in enumerate(frames):
        T = rows[:, 1 + 16 * k : 17 + 16 * k].reshape(-1, 4, 4)
        np.testing.assert_allclose(T, reference[frame], rtol=0, atol=1e-12)
    J = rows[:, 1 + 16 * len(frames) :].reshape(-1, 6, mech.dof)
    atol = NEWTON_JACOBIAN if example in NEWTON else 1e-12
    np.testing.assert_allclose(J, mech.jacobian(Q, frames[-1]), rtol=0, atol=atol)


def test_a_loop_that_cannot_be_assembled_returns_1_and_nan(tmp_path):
    from test_loops import planar_fourbar

    # a triple rocker cannot point its input link away from the rocker (see test_loops)
    mech = planar_fourbar(0.28, 0.35, 0.3, 0.4, math.radians(60))
    lib, name = compiled(mech, tmp_path)
    T = np.zeros((len(mech.frames), 16))
    J = np.zeros(6 * mech.dof)
    pointer = lambda a: a.ctypes.data_as(ctypes.c_void_p)  # noqa: E731
    for angle, code in ((0.0, 0), (math.radians(120), 1)):
        q = np.array([angle])
        assert getattr(lib, f"{name}_fk")(pointer(q), pointer(T)) == code
        assert getattr(lib, f"{name}_fk_frame")(pointer(q), 0, pointer(T[0])) == code
        assert getattr(lib, f"{name}_jacobian")(pointer(q), 0, pointer(J)) == code
        assert np.isnan(T).all() == bool(code) and np.isnan(J).all() == bool(code)


@pytest.mark.skipif(shutil.which("g++") is None, reason="no C++ compiler (g++)")
@pytest.mark.parametrize("model_name", ["6dof", "int", "sin", "namespace", "Robot"])
def test_any_model_name_gives_code_that_compiles(model_name, tmp_path, rng):
    """A model named like a number, a keyword or a libm function still gives valid C and C++
    (the prefix and namespace get ``m_``), which computes the same poses."""
    from cad2sim.codegen import c_identifier

    source = cad2sim.load(EXAMPLES / "scara")
    mech = cad2sim.Mechanism(dataclasses.replace(source.model, name=model_name))
    name = c_identifier(model_name)
    assert name == (model_name.lower() if model_name == "Robot" else f"m_{model_name}")
    lib, _ = built_from(mech, tmp_path / "c", name)
    q = mech.sample(1, rng)[0]
    T = np.zeros((len(mech.frames), 16))
    status = lib[f"{name}_fk"](
        np.ascontiguousarray(q).ctypes.data_as(ctypes.c_void_p), T.ctypes.data_as(ctypes.c_void_p)
    )
    assert status == 0
    np.testing.assert_allclose(T[-1].reshape(4, 4), mech.fk(q)[mech.frames[-1]], atol=1e-12)
    write_c(mech, tmp_path / "cpp", lang="cpp")
    dof = f"{name}::{name.upper()}_DOF"
    (tmp_path / "cpp" / "main.cpp").write_text(
        f'#include "{name}_kinematics.hpp"\nint main() {{ return {dof} == 4 ? 0 : 1; }}\n'
    )
    run = subprocess.run(
        ["g++", "-std=c++17", "-Wall", "-Wextra", "-pedantic", "-Werror", "-o",
         str(tmp_path / "main"), str(tmp_path / "cpp" / "main.cpp")],
        capture_output=True, text=True,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert subprocess.run([str(tmp_path / "main")]).returncode == 0


def built_from(mech, folder, name):
    write_c(mech, folder)
    return built(folder, name)


def test_golden_comparison_takes_last_bit_differences_and_nothing_else(tmp_path):
    """A constant whose last bit differs (sin(15 deg) on another libm) passes; a changed
    statement or a number off by more than round-off does not."""
    golden = GOLDEN / "scara_kinematics.c"
    text = golden.read_text()
    copy = tmp_path / "golden.c"
    copy.write_text(text)
    assert "0.25881895959357537" in text
    assert_matches_golden(text.replace("0.25881895959357537", "0.2588189595935754"), copy)
    with pytest.raises(AssertionError):
        assert_matches_golden(text.replace("0.25881895959357537", "0.2588189595936"), copy)
    with pytest.raises(AssertionError):
        assert_matches_golden(text.replace("double", "float", 1), copy)


DYNAMIC = [e for e in GENERATED if e not in NEWTON]  # Newton loops: no generated dynamics


@pytest.mark.parametrize("example", DYNAMIC)
def test_generated_dynamics_match_the_numpy_dynamics(example, tmp_path, rng):
    """inverse_dynamics, mass_matrix and gravity of the generated C against the numpy
    reference (itself tested against pinocchio, and through loops by power balance)."""
    mech = cad2sim.load(EXAMPLES / example, kernel="numpy")
    lib, name = compiled(mech, tmp_path)
    Q = mech.sample(100, rng)
    Qd, Qdd = rng.normal(size=Q.shape), rng.normal(size=Q.shape)
    g = np.array([0.3, -0.5, -9.81])
    tau_ref, M_ref = mech.inverse_dynamics(Q, Qd, Qdd, g), mech.mass_matrix(Q)
    gravity_ref = mech.gravity(Q, g)

    def at(a):
        return np.ascontiguousarray(a).ctypes.data_as(ctypes.c_void_p)

    tau, M, hold = np.zeros(mech.dof), np.zeros((mech.dof, mech.dof)), np.zeros(mech.dof)
    for n in range(len(Q)):
        assert (
            getattr(lib, f"{name}_inverse_dynamics")(
                at(Q[n]), at(Qd[n]), at(Qdd[n]), at(g), at(tau)
            )
            == 0
        )
        assert getattr(lib, f"{name}_mass_matrix")(at(Q[n]), at(M)) == 0
        assert getattr(lib, f"{name}_gravity")(at(Q[n]), at(g), at(hold)) == 0
        np.testing.assert_allclose(tau, tau_ref[n], rtol=0, atol=1e-12 * np.abs(tau_ref).max())
        np.testing.assert_allclose(M, M_ref[n], rtol=0, atol=1e-12 * np.abs(M_ref).max())
        np.testing.assert_allclose(hold, gravity_ref[n], rtol=0, atol=1e-12 * np.abs(tau_ref).max())


def test_models_with_newton_loops_get_no_generated_dynamics_and_say_so(tmp_path):
    mech = cad2sim.load(EXAMPLES / "rssr")
    write_c(mech, tmp_path)
    text = (tmp_path / "rssr_kinematics.h").read_text()
    assert "rssr_fk" in text and "inverse_dynamics" not in text
    assert "a loop is solved by Newton's method here" in text


def test_the_header_only_cpp_has_the_dynamics(tmp_path, rng):
    mech = cad2sim.load(EXAMPLES / "palletizer", kernel="numpy")
    write_c(mech, tmp_path, lang="cpp")
    (tmp_path / "main.cpp").write_text(
        '#include <cstdio>\n#include "palletizer_kinematics.hpp"\n'
        "int main() { double q[4], qd[4], qdd[4], g[3] = {0, 0, -9.81}, tau[4], M[16];\n"
        '  while (std::scanf("%lf %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf", q, q + 1, q + 2,'
        " q + 3, qd, qd + 1, qd + 2, qd + 3, qdd, qdd + 1, qdd + 2, qdd + 3) == 12) {\n"
        "    palletizer::inverse_dynamics(q, qd, qdd, g, tau); palletizer::mass_matrix(q, M);\n"
        '    for (double x : tau) std::printf("%.17g ", x);\n'
        '    for (double x : M) std::printf("%.17g ", x);\n'
        '    std::printf("\\n"); } }\n'
    )
    built_cpp(tmp_path)
    Q = mech.sample(20, rng)
    Qd, Qdd = rng.normal(size=Q.shape), rng.normal(size=Q.shape)
    text = "\n".join(" ".join(f"{v:.17g}" for v in row) for row in np.hstack([Q, Qd, Qdd]))
    result = subprocess.run([str(tmp_path / "main")], input=text, capture_output=True, text=True)
    rows = np.array([[float(x) for x in line.split()] for line in result.stdout.splitlines()])
    tau = mech.inverse_dynamics(Q, Qd, Qdd)
    np.testing.assert_allclose(rows[:, :4], tau, rtol=0, atol=1e-12 * np.abs(tau).max())
    M = mech.mass_matrix(Q).reshape(len(Q), -1)
    np.testing.assert_allclose(rows[:, 4:], M, rtol=0, atol=1e-12 * np.abs(M).max())
