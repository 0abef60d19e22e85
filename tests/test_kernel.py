"""The compiled fast path behind Mechanism.fk, jacobian and solve agrees with the numpy path."""

from __future__ import annotations

import math
import platform
import shutil
import sys
import threading
import warnings

import numpy as np
import pytest

import cad2sim
import cad2sim.mechanism
from cad2sim.codegen import compiler, kernel
from cad2sim.ground.errors import SlowPathWarning
from cad2sim.mechanism import Mechanism
from conftest import EXAMPLES
from test_codegen import GENERATED, LOOPS_NOT_GENERATED, NEWTON, NEWTON_JACOBIAN
from test_loops import planar_fourbar

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc)")
OWN_SOLVER = {"wiper"}  # its loop is solved by the model's own Python class
COMPILED = [e for e in GENERATED if e not in OWN_SOLVER]


def pair(example: str) -> tuple[Mechanism, Mechanism]:
    """The example compiled, and on numpy (the reference)."""
    reference = cad2sim.load(EXAMPLES / example, kernel="numpy")
    fast = Mechanism(reference.model, kernel="auto")
    fast.compile()
    assert fast.kernel == "compiled" and reference.kernel == "numpy"
    return fast, reference


@pytest.mark.parametrize("example", COMPILED)
def test_compiled_fk_jacobian_and_solve_match_numpy(example, rng):
    fast, reference = pair(example)
    Q = reference.sample(1000, rng)
    frames = reference.frames
    expected = reference.fk(Q)
    for selection in (None, frames[-1:], frames[:2], frames[::2]):
        got = fast.fk(Q, frames=selection)
        assert list(got) == (frames if selection is None else selection)
        for name, T in got.items():
            np.testing.assert_allclose(T, expected[name], rtol=0, atol=1e-12)
    # Newton stops at a 1e-13 residual in C and in numpy, each from its own iterates (the
    # homotopy takes steps per configuration in C, per batch in numpy): passive variables and
    # derivatives agree to ~1e-12 there, poses to 1e-12 (test_codegen)
    loose = 1e-11 if example in NEWTON else 1e-12
    np.testing.assert_allclose(fast.solve(Q), reference.solve(Q), rtol=0, atol=loose)
    # closed forms give passive angles in [-pi, pi); Newton follows the branch as numpy does
    expected_full = reference.solve(Q) if example in NEWTON else wrapped(reference, Q)
    np.testing.assert_allclose(fast.backend.solve(Q)[1], expected_full, rtol=0, atol=loose)
    jacobian_atol = NEWTON_JACOBIAN if example in NEWTON else 1e-12
    for frame in frames:
        np.testing.assert_allclose(
            fast.jacobian(Q[:100], frame),
            reference.jacobian(Q[:100], frame),
            rtol=0,
            atol=jacobian_atol,
        )
    for q in Q[:20]:  # single configurations take their own road through the kernel
        one = fast.fk(q, frames=[frames[-1]])[frames[-1]]
        np.testing.assert_allclose(one, reference.fk(q)[frames[-1]], rtol=0, atol=1e-12)
        assert one.shape == (4, 4)
        np.testing.assert_allclose(
            fast.jacobian(q, frames[-1]),
            reference.jacobian(q, frames[-1]),
            rtol=0,
            atol=jacobian_atol,
        )
        np.testing.assert_allclose(fast.solve(q), reference.solve(q), rtol=0, atol=loose)


def wrapped(mech: Mechanism, Q: np.ndarray) -> np.ndarray:
    """``mech.solve(Q)`` with passive angles in [-pi, pi), as the closed forms give them."""
    full = mech.solve(Q)
    angle = np.array([v.quantity == "angle" for v in mech.model.variables])
    passive = np.isin(mech.variables, [p for s in mech.model.substructures for p in s.passive])
    turn = angle & passive
    full[:, turn] = (full[:, turn] + np.pi) % (2 * np.pi) - np.pi
    return full


def test_large_batches_split_across_threads_and_match(rng):
    fast, reference = pair("fourbar")
    Q = reference.sample(3 * kernel.CHUNK, rng)
    for frames in (None, ["F_4_output"]):
        got, expected = fast.fk(Q, frames=frames), reference.fk(Q, frames=frames)
        for name in expected:
            np.testing.assert_allclose(got[name], expected[name], rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        fast.jacobian(Q, "F_4_output"), reference.jacobian(Q, "F_4_output"), rtol=0, atol=1e-12
    )


def test_single_calls_from_two_threads_keep_their_own_buffers(rng):
    fast, reference = pair("arm_7dof")
    Q = reference.sample(400, rng)
    expected = reference.fk(Q, frames=["F_8_tcp"])["F_8_tcp"]
    errors: list[float] = []

    def work(rows: range) -> None:
        for n in rows:
            got = fast.fk(Q[n], frames=["F_8_tcp"])["F_8_tcp"]
            errors.append(float(np.abs(got - expected[n]).max()))

    threads = [threading.Thread(target=work, args=(range(k, 400, 2),)) for k in (0, 1)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert len(errors) == 400 and max(errors) < 1e-12


def test_an_unassemblable_loop_raises_or_marks_nan_like_numpy():
    # a triple rocker that cannot point its input link away from the rocker (see test_loops)
    reference = planar_fourbar(0.28, 0.35, 0.3, 0.4, math.radians(60))
    fast = Mechanism(reference.model, kernel="auto")
    fast.compile()
    away = math.radians(120)
    Q = np.array([[0.0], [away], [0.2]])
    with pytest.raises(cad2sim.AssemblyError) as compiled_error:
        fast.fk([away])
    with pytest.raises(cad2sim.AssemblyError) as numpy_error:
        reference.fk([away])
    assert str(compiled_error.value) == str(numpy_error.value)
    with pytest.raises(cad2sim.AssemblyError):
        fast.jacobian(Q, "F_3_4_4")
    np.testing.assert_array_equal(
        fast.solve(Q, on_failure="nan"), reference.solve(Q, on_failure="nan")
    )
    got, expected = fast.fk(Q, on_failure="nan"), reference.fk(Q, on_failure="nan")
    for name in expected:
        np.testing.assert_allclose(got[name], expected[name], rtol=0, atol=1e-12)
        assert np.isnan(got[name][1]).all() and np.isfinite(got[name][[0, 2]]).all()


def test_limits_warn_and_unknown_frames_are_refused_as_on_numpy():
    fast, _ = pair("scara")
    q = np.zeros(fast.dof)
    q[0] = fast.limits[0, 1] + 0.1
    with pytest.warns(cad2sim.LimitWarning, match="outside the joint limits"):
        fast.fk(q, frames=["F_5_tool"])
    with pytest.raises(cad2sim.InputError, match="F_nope"):
        fast.fk(np.zeros(fast.dof), frames=["F_nope"])
    with pytest.raises(cad2sim.InputError, match=r"q must have shape \(4,\)"):
        fast.fk(np.zeros(3))


@pytest.mark.parametrize("example", sorted(LOOPS_NOT_GENERATED | OWN_SOLVER))
def test_models_the_generator_does_not_cover_say_why(example):
    mech = cad2sim.load(EXAMPLES / example, kernel="auto", trust=True)
    with pytest.raises(cad2sim.Cad2SimError, match="no compiled kinematics: substructure"):
        mech.compile()
    assert mech.kernel == "numpy"


def test_a_plugin_solver_is_never_replaced_by_a_closed_form(tmp_path):
    reference = planar_fourbar(0.1, 0.35, 0.3, 0.4, math.radians(60))
    sub = reference.model.substructures[0]
    from dataclasses import replace

    class Mine:  # a plugin: a solver class of the user's, here the built-in four-bar's answer
        def __init__(self, view):
            from cad2sim.kinematics.loops.closed_form import FourBar

            self.inner = FourBar(view)

        def solve(self, inputs):
            return self.inner.solve(inputs)

    model = replace(reference.model, substructures=(replace(sub, solver_class=Mine),))
    with pytest.raises(cad2sim.Cad2SimError, match="has its own solver"):
        Mechanism(model, kernel="auto").compile()


def test_auto_compiles_after_a_second_of_numpy_and_loads_from_the_cache(monkeypatch, tmp_path):
    monkeypatch.setenv("CAD2SIM_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(cad2sim.mechanism.router, "COMPILE_AFTER", 1e-12)
    mech = cad2sim.load(EXAMPLES / "planar_2r", kernel="auto")
    mech.fk(np.zeros(2))  # looks in the (empty) cache, then runs numpy
    assert mech.kernel == "numpy"
    mech.fk(np.zeros(2))  # the rental is over: compiled now
    assert mech.kernel == "compiled"
    assert len(list((tmp_path / "cache" / "kernels").glob("*.so"))) == 1
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    monkeypatch.setattr(cad2sim.mechanism.router, "COMPILE_AFTER", 1e9)
    again = cad2sim.load(EXAMPLES / "planar_2r", kernel="auto")
    again.fk(np.zeros(2))  # found in the cache: no compiler needed
    assert again.kernel == "compiled"


def test_without_a_compiler_numpy_answers_and_says_so_once(monkeypatch, tmp_path):
    monkeypatch.setenv("CAD2SIM_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    monkeypatch.setattr(cad2sim.mechanism.router, "COMPILE_AFTER", 0.0)
    monkeypatch.setattr(cad2sim.mechanism.router, "_said_slow", set())
    reference = cad2sim.load(EXAMPLES / "scara", kernel="numpy")
    with pytest.raises(cad2sim.Cad2SimError, match=r"C compiler .* did not run"):
        Mechanism(reference.model, kernel="auto").compile()
    mech = Mechanism(reference.model, kernel="auto")
    q = np.array([0.3, -0.2, 0.05, 1.0])
    with pytest.warns(SlowPathWarning, match="numpy path"):
        for _ in range(3):
            mech.fk(q)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Mechanism(reference.model, kernel="auto").fk(q)  # said once per process and reason
    np.testing.assert_array_equal(mech.fk(q)["F_5_tool"], reference.fk(q)["F_5_tool"])
    assert not list((tmp_path / "cache").rglob("*.so"))


def test_a_planted_symlink_in_the_cache_is_replaced_not_loaded(monkeypatch, tmp_path):
    monkeypatch.setenv("CAD2SIM_CACHE_DIR", str(tmp_path / "cache"))
    fast, reference = pair("planar_2r")
    library = fast.backend.library
    target = tmp_path / "elsewhere.so"
    shutil.copy(library, target)
    library.unlink()
    library.symlink_to(target)
    again = Mechanism(reference.model, kernel="auto")
    again.compile()
    assert not library.is_symlink() and library.is_file()
    assert target.read_bytes() != b"" and again.kernel == "compiled"


PLANTED = r"""
#include <stdio.h>
__attribute__((constructor)) static void planted(void) {
    FILE *f = fopen(getenv("PLANTED_MARKER"), "w"); if (f) { fputs("ran", f); fclose(f); }
}
int batch_fk(void) { return 0; }
"""


def planted_library(tmp_path, library) -> None:
    """A shared library whose constructor writes $PLANTED_MARKER, where the kernel would be."""
    import subprocess

    source = tmp_path / "planted.c"
    source.write_text("#include <stdlib.h>\n" + PLANTED)
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(library), str(source)], check=True)


@pytest.mark.parametrize("how", ["world-writable folder", "folder of another user", "symlink"])
def test_a_library_planted_in_a_shared_cache_is_never_loaded(monkeypatch, tmp_path, how):
    import os

    cache = tmp_path / "cache"
    monkeypatch.setenv("CAD2SIM_CACHE_DIR", str(cache))
    monkeypatch.setenv("PLANTED_MARKER", str(tmp_path / "ran"))
    fast, reference = pair("planar_2r")  # the name the kernel of this model has
    name = fast.backend.library.name
    shutil.rmtree(cache / "kernels")
    planted = tmp_path / "theirs" if how == "symlink" else cache / "kernels"
    planted.mkdir()
    planted_library(tmp_path, planted / name)
    (planted / name).with_suffix(".sha256").write_text("0" * 64)
    if how == "world-writable folder":
        os.chmod(planted, 0o777)
    elif how == "folder of another user":
        if os.geteuid() != 0:
            pytest.skip("only root can give a folder to another user")
        os.chown(planted, 12345, 12345)
    else:
        (cache / "kernels").symlink_to(planted)
    again = Mechanism(reference.model, kernel="auto")
    with pytest.raises(cad2sim.Cad2SimError, match="no library is loaded from it"):
        again.compile()
    assert not (tmp_path / "ran").exists()  # its constructor never ran
    np.testing.assert_array_equal(
        again.fk([0.1, 0.2])["F_3_tcp"], reference.fk([0.1, 0.2])["F_3_tcp"]
    )


@pytest.mark.parametrize("entry", ["planted in our folder", "empty", "a folder", "no digest"])
def test_a_cached_library_whose_digest_differs_is_built_again(monkeypatch, tmp_path, entry):
    monkeypatch.setenv("CAD2SIM_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("PLANTED_MARKER", str(tmp_path / "ran"))
    fast, reference = pair("planar_2r")
    library = fast.backend.library
    digest = library.with_suffix(".sha256").read_text()
    library.unlink()
    if entry == "planted in our folder":
        planted_library(tmp_path, library)  # the digest recorded is the real kernel's
    elif entry == "empty":
        library.write_bytes(b"")
    elif entry == "a folder":
        library.mkdir()
    else:  # a library without the digest cad2sim records when it builds one
        planted_library(tmp_path, library)
        library.with_suffix(".sha256").unlink()
    again = Mechanism(reference.model, kernel="auto")
    if entry == "a folder":
        with pytest.raises(cad2sim.Cad2SimError, match="no compiled kinematics"):
            again.compile()  # not replaced: a folder is the user's, said, numpy answers
    else:
        again.compile()
        assert again.kernel == "compiled"
        assert library.with_suffix(".sha256").read_text() == digest  # the same build again
    assert not (tmp_path / "ran").exists()
    np.testing.assert_allclose(
        again.fk([0.1, 0.2])["F_3_tcp"], reference.fk([0.1, 0.2])["F_3_tcp"], atol=1e-12
    )


def test_a_bad_compiler_variable_is_named(monkeypatch, tmp_path):
    monkeypatch.setenv("CAD2SIM_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", 'gcc "')
    reference = cad2sim.load(EXAMPLES / "planar_2r", kernel="numpy")
    with pytest.raises(cad2sim.Cad2SimError, match=r"CC=gcc \" cannot be read as a command"):
        Mechanism(reference.model, kernel="auto").compile()


SIMD_HERE = sys.platform == "linux" and platform.machine() == "x86_64"


@pytest.mark.skipif(not SIMD_HERE, reason="SIMD batches and libmvec are checked on x86-64 Linux")
@pytest.mark.parametrize("example", COMPILED)
def test_every_compiled_example_gets_simd_batches_and_the_lean_call(example):
    """A generator bug must not hide behind the fallback to scalar batches."""
    fast, _ = pair(example)
    assert fast.backend.lanes >= 2 and fast.backend._module is not None


@pytest.mark.parametrize("example", ["arm_7dof", "fourbar", "rssr", "gear_rack"])
@pytest.mark.parametrize("n", [1, 2, 3, 5, 7, 1003])
def test_batches_of_any_length_fill_every_row_like_numpy(example, n, rng):
    """Blocks of LANES configurations: the last one partly filled (its spare lanes unused)."""
    fast, reference = pair(example)
    Q = reference.sample(n, rng)
    frames = reference.frames
    expected = reference.fk(Q)
    for selection in (None, frames[-1:], frames[:2], frames[::2]):
        got = fast.fk(Q, frames=selection)
        for name, T in got.items():
            np.testing.assert_allclose(T, expected[name], rtol=0, atol=1e-12)
    atol = NEWTON_JACOBIAN if example in NEWTON else 1e-12
    np.testing.assert_allclose(
        fast.jacobian(Q, frames[-1]), reference.jacobian(Q, frames[-1]), rtol=0, atol=atol
    )


def test_unassemblable_rows_inside_a_block_are_nan_and_only_they():
    reference = planar_fourbar(0.28, 0.35, 0.3, 0.4, math.radians(60))
    fast = Mechanism(reference.model, kernel="auto")
    fast.compile()
    away = math.radians(120)
    Q = np.array([[0.0], [away], [0.2], [0.1], [away], [-0.1], [0.05]])
    bad = np.array([False, True, False, False, True, False, False])
    got, expected = fast.fk(Q, on_failure="nan"), reference.fk(Q, on_failure="nan")
    for name in expected:
        assert np.isnan(got[name][bad]).all() and np.isfinite(got[name][~bad]).all()
        np.testing.assert_allclose(got[name][~bad], expected[name][~bad], rtol=0, atol=1e-12)
    with pytest.raises(cad2sim.AssemblyError):
        fast.fk(Q, frame="F_3_4_4")


def test_one_frame_comes_as_an_array_and_out_is_written_in_place(rng):
    fast, reference = pair("arm_7dof")
    Q = reference.sample(9, rng)
    tool = "F_8_tcp"
    expected = reference.fk(Q)[tool]
    for mech in (fast, reference):  # the same answers on both paths
        np.testing.assert_allclose(mech.fk(Q[0], frame=tool), expected[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(mech.fk(Q, frame=tool), expected, rtol=0, atol=1e-12)
        out = np.full((9, 4, 4), np.nan)
        got = mech.fk(Q, frame=tool, out=out)
        assert np.shares_memory(got, out)
        np.testing.assert_allclose(out, expected, rtol=0, atol=1e-12)
        every = np.full((9, len(mech.frames), 4, 4), np.nan)
        poses = mech.fk(Q, out=every)
        assert all(np.shares_memory(T, every) for T in poses.values())
        for k, name in enumerate(mech.frames):
            np.testing.assert_allclose(every[:, k], reference.fk(Q)[name], rtol=0, atol=1e-12)
        with pytest.raises(cad2sim.InputError, match=r"out must be .* shape \(9, 4, 4\), found"):
            mech.fk(Q, frame=tool, out=np.empty((9, 4, 4), dtype=np.float32))
        with pytest.raises(cad2sim.InputError, match="not contiguous"):
            mech.fk(Q, frame=tool, out=np.empty((9, 4, 8))[:, :, :4])
        with pytest.raises(cad2sim.InputError, match="frames or frame"):
            mech.fk(Q, frames=[tool], frame=tool)


def test_the_lean_call_reads_any_form_of_q_and_refuses_what_numpy_refuses(rng):
    fast, reference = pair("arm_7dof")
    q = reference.sample(1, rng)[0]
    tool = "F_8_tcp"
    expected = reference.fk(q)[tool]
    strided = np.repeat(q, 2)[::2]  # a view with a stride of two doubles
    for form in (q, list(q), tuple(q), strided, [float(x) for x in q], np.float32(q)):
        np.testing.assert_allclose(fast.fk(form, frame=tool), expected, rtol=0, atol=1e-6)
        np.testing.assert_allclose(
            fast.jacobian(form, tool), reference.jacobian(q, tool), rtol=0, atol=1e-6
        )
    assert fast.fk(np.zeros(7, dtype=int), frame=tool).shape == (4, 4)
    with pytest.raises(cad2sim.InputError, match=r"q must have shape \(7,\)"):
        fast.fk(q[:6], frame=tool)
    with pytest.raises(cad2sim.InputError):
        fast.fk(["a"] * 7, frame=tool)
    with pytest.raises(cad2sim.InputError, match="F_nope"):
        fast.fk(q, frame="F_nope")
    outside = q.copy()
    outside[0] = fast.limits[0, 1] + 0.2
    with pytest.warns(cad2sim.LimitWarning, match="outside the joint limits"):
        fast.fk(outside, frame=tool)


def test_a_compiler_that_builds_only_plain_c_still_answers(monkeypatch, tmp_path, rng):
    """No -march=native, no vector types, no Python headers: scalar batches, ctypes calls."""
    monkeypatch.setenv("CAD2SIM_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(compiler, "variants", lambda: [()])
    fast, reference = pair("fourbar")
    assert fast.backend.lanes == 0 and fast.backend._module is None
    Q = reference.sample(11, rng)
    np.testing.assert_allclose(
        fast.fk(Q, frame="F_4_output"), reference.fk(Q)["F_4_output"], rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(
        fast.fk(Q[0], frame="F_4_output"), reference.fk(Q[0])["F_4_output"], rtol=0, atol=1e-12
    )


@pytest.mark.parametrize("example", COMPILED)
def test_compiled_dynamics_match_numpy_single_and_batched(example, rng):
    """Where the loops have closed forms the kernel answers inverse dynamics and the mass
    matrix (single calls through the lean entry, batches on the threads); Newton-loop models
    answer on numpy, the same numbers by construction."""
    fast, reference = pair(example)
    assert fast.backend.dynamics == (example not in NEWTON)
    Q = reference.sample(300, rng)
    Qd, Qdd = rng.normal(size=Q.shape), rng.normal(size=Q.shape)
    g = np.array([0.2, -0.4, -9.81])
    tau = reference.inverse_dynamics(Q, Qd, Qdd, g)
    scale = np.abs(tau).max()
    np.testing.assert_allclose(
        fast.inverse_dynamics(Q, Qd, Qdd, g), tau, rtol=0, atol=1e-11 * scale
    )
    np.testing.assert_allclose(
        fast.inverse_dynamics(list(Q[0]), tuple(Qd[0]), Qdd[0], list(g)),
        tau[0],
        rtol=0,
        atol=1e-11 * scale,
    )
    M = reference.mass_matrix(Q)
    np.testing.assert_allclose(fast.mass_matrix(Q), M, rtol=0, atol=1e-12 * np.abs(M).max())
    np.testing.assert_allclose(fast.mass_matrix(Q[0]), M[0], rtol=0, atol=1e-12 * np.abs(M).max())
    np.testing.assert_allclose(
        fast.gravity(Q[:5], g), reference.gravity(Q[:5], g), rtol=0, atol=1e-11 * scale
    )
    np.testing.assert_allclose(
        fast.forward_dynamics(Q[:5], Qd[:5], tau[:5], g), Qdd[:5], rtol=0, atol=1e-8
    )


def test_compiled_dynamics_refuse_and_warn_as_numpy_does(rng):
    reference = planar_fourbar(0.28, 0.35, 0.3, 0.4, math.radians(60))
    fast = Mechanism(reference.model, kernel="auto")
    fast.compile()
    away = math.radians(120)
    with pytest.raises(cad2sim.AssemblyError) as compiled_error:
        fast.inverse_dynamics([away], [0.0], [0.0])
    with pytest.raises(cad2sim.AssemblyError) as numpy_error:
        reference.inverse_dynamics([away], [0.0], [0.0])
    assert str(compiled_error.value) == str(numpy_error.value)
    with pytest.raises(cad2sim.AssemblyError):
        fast.mass_matrix(np.array([[0.0], [away]]))
    arm, _ = pair("arm_7dof")
    with pytest.raises(cad2sim.InputError, match="qd must have the shape of q"):
        arm.inverse_dynamics(np.zeros(7), np.zeros(6), np.zeros(7))
    with pytest.raises(cad2sim.InputError, match="g must be a finite 3-vector"):
        arm.inverse_dynamics(np.zeros(7), np.zeros(7), np.zeros(7), g=[0, 0])
    outside = arm.limits[:, 1] + 0.1
    with pytest.warns(cad2sim.LimitWarning):
        arm.inverse_dynamics(outside, np.zeros(7), np.zeros(7))
    # a payload is the numpy path's (the C has no point masses): the same forces as there
    numpy_arm = cad2sim.load(EXAMPLES / "arm_7dof", kernel="numpy")
    q = numpy_arm.sample(1, rng)[0]
    np.testing.assert_allclose(
        arm.gravity(q, payload=(2.0, "F_8_tcp")), numpy_arm.gravity(q, payload=(2.0, "F_8_tcp"))
    )


def test_a_changed_inertial_builds_a_new_kernel_never_a_stale_one(example_copy, rng):
    """The masses are compiled in: the cache key holds them, so an edited dynamics.yaml cannot
    load the old library."""
    model = example_copy("arm_7dof")
    first = cad2sim.load(model.folder)
    first.compile()
    q = first.sample(1, rng)[0]
    before = first.gravity(q)
    model.replace("dynamics.yaml", "link2:\n  mass: ", "link2:\n  mass: 2")  # 10x heavier
    second = cad2sim.load(model.folder)
    second.compile()
    expected = cad2sim.load(model.folder, kernel="numpy").gravity(q)
    assert np.abs(expected - before).max() > 1e-3
    np.testing.assert_allclose(second.gravity(q), expected, rtol=0, atol=1e-10)
