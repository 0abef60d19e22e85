"""Generated kinematics in C: the paper's outlook, dependency-free source for a model's FK.

``write_c(kin, folder)`` writes ``<name>_kinematics.h`` and ``<name>_kinematics.c`` (C99).  The
generator does the initial traversal: every constant link and joint displacement is multiplied
out and printed as a number (exact zeros and ones dropped), each joint's sine and cosine is
computed once, and only the links the generated frames need are evaluated.  The interface (SI
units, row-major 4x4, world axes)::

    #define <NAME>_DOF <n>          independent coordinates, in kin.coordinates order
    #define <NAME>_NFRAMES <m>      the generated frames
    extern const char *const <name>_coordinate_names[<NAME>_DOF];
    extern const char *const <name>_frame_names[<NAME>_NFRAMES];
    extern const double <name>_limits[<NAME>_DOF][2];
    int <name>_fk(const double q[], double T[][16]);                /* all generated frames */
    int <name>_fk_frame(const double q[], int frame, double T[16]);  /* one, by index */
    int <name>_jacobian(const double q[], int frame, double J[]);    /* 6 x DOF, row-major,
                                                                        linear then angular */

Every function returns 0, or 1 when a closed loop cannot be assembled at ``q`` (the outputs are
then NaN).  Closed loops are generated from the exact closed forms (parallelogram, four-bar,
slider-crank: passive variables and their derivatives as expressions of the input); every other
loop as the auto solver's Newton method (:mod:`cad2sim.codegen.c_newton`); a loop with a plugin
solver of the user's is refused with its name.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np

from cad2sim.codegen.c_dynamics import dynamics_declarations, dynamics_supported
from cad2sim.codegen.c_newton import NumericLoop, numeric_loop, why_not_numeric
from cad2sim.codegen.c_source import derivative_width, source
from cad2sim.ground.errors import ExportError
from cad2sim.ground.staging import check_output, install, staged
from cad2sim.kinematics.loops.closed_form import CLOSED_FORMS
from cad2sim.kinematics.loops.protocol import LoopSetupError
from cad2sim.kinematics.loops.symbolic import Expr
from cad2sim.kinematics.model_kinematics import Kinematics
from cad2sim.model.graph import BASE
from cad2sim.version import __version__

if TYPE_CHECKING:
    from cad2sim.model.model import Substructure

MAX_STEPS = 20_000  # joint steps unrolled in one generation (about 30 lines of C each)
# Names a generated prefix or namespace must not take: C and C++ keywords, and what <math.h>,
# <stdlib.h>, <string.h> and <stddef.h> declare at file scope (a namespace `sin` clashes)
RESERVED = frozenset(
    {
        "alignas", "alignof", "and", "and_eq", "asm", "auto", "bitand", "bitor", "bool", "break",
        "case", "catch", "char", "char8_t", "char16_t", "char32_t", "class", "compl", "concept",
        "const", "consteval", "constexpr", "constinit", "const_cast", "continue", "co_await",
        "co_return", "co_yield", "decltype", "default", "delete", "do", "double", "dynamic_cast",
        "else", "enum", "explicit", "export", "extern", "false", "float", "for", "friend", "goto",
        "if", "inline", "int", "long", "mutable", "namespace", "new", "noexcept", "not", "not_eq",
        "nullptr", "operator", "or", "or_eq", "private", "protected", "public", "register",
        "reinterpret_cast", "requires", "restrict", "return", "short", "signed", "sizeof",
        "static", "static_assert", "static_cast", "struct", "switch", "template", "this",
        "thread_local", "throw", "true", "try", "typedef", "typeid", "typename", "union",
        "unsigned", "using", "virtual", "void", "volatile", "wchar_t", "while", "xor", "xor_eq",
        "std", "main", "errno", "assert", "abs", "acos", "asin", "atan", "atan2", "cbrt", "ceil",
        "cos", "cosh", "exp", "exp2", "fabs", "floor", "fma", "fmax", "fmin", "fmod", "frexp",
        "hypot", "ldexp", "log", "log10", "log2", "modf", "nan", "pow", "round", "sin", "sinh",
        "sqrt", "tan", "tanh", "trunc", "abort", "atexit", "atof", "atoi", "calloc", "div",
        "exit", "free", "getenv", "malloc", "qsort", "rand", "realloc", "system", "memcpy",
        "memmove", "memset", "strcmp", "strcpy", "strlen", "offsetof", "size_t", "ptrdiff_t",
        "NULL",
    }
)  # fmt: skip


def c_identifier(name: str) -> str:
    """The model's name as the generated code's prefix and namespace: lower case, and a valid
    C and C++ identifier that clashes with no keyword or library name (``6dof`` -> ``m_6dof``,
    ``int`` -> ``m_int``)."""
    symbol = name.lower()
    return symbol if symbol[0].isalpha() and symbol not in RESERVED else f"m_{symbol}"


class HasKinematics(Protocol):
    """A Mechanism, as the generator sees it: anything with the model's Kinematics."""

    @property
    def kinematics(self) -> Kinematics: ...


def write_c(
    mechanism: Kinematics | HasKinematics,
    folder: str | Path,
    frames: list[str] | None = None,
    lang: str = "c",
    force: bool = False,
) -> list[Path]:
    """Write the forward kinematics of ``mechanism`` (a Mechanism, or its Kinematics) into
    ``folder``: the C99 header and source, or with ``lang="cpp"`` one header-only C++17 file
    (``namespace <name>``, std::array overloads).
    Whole or not at all; files cad2sim did not write are replaced only with ``force``.

    Raises:
        ExportError: a loop cannot be generated, a frame is unknown, the output is inside the
            model folder, or files are in the way.
    """
    kin = mechanism if isinstance(mechanism, Kinematics) else mechanism.kinematics
    check_output(Path(folder), kin.model.folder)
    model = kin.model
    wanted = frames or kin.frames
    unknown = [f for f in wanted if f not in model.frame]
    if unknown:
        raise ExportError(f"unknown frame(s) {', '.join(unknown)}")
    name = c_identifier(model.name)
    check_size(kin, wanted)
    loop_kinds(kin)  # every loop can be generated, or ExportError says which cannot
    loops = loop_plans(kin)
    if lang not in ("c", "cpp"):
        raise ExportError(f"unknown language {lang!r}; expected c or cpp")
    folder = Path(folder)
    with staged(folder.parent, ".cad2sim-codegen-") as staging:
        if lang == "c":
            (staging / f"{name}_kinematics.h").write_text(header(kin, wanted, name))
            (staging / f"{name}_kinematics.c").write_text(source(kin, wanted, name, loops))
        else:
            (staging / f"{name}_kinematics.hpp").write_text(_cpp(kin, wanted, name, loops))
        return install(staging, folder, force)


def loop_plans(kin: Kinematics) -> dict[str, dict[str, Expr] | NumericLoop]:
    """How the C solves each substructure: its passive variables as exact expressions of its
    input where a closed form describes it, else Newton's method on the auto solver's branch.

    Raises:
        ExportError: a substructure has neither (a plugin solver of the user's).
    """
    out: dict[str, dict[str, Expr] | NumericLoop] = {}
    for sub in kin.model.substructures:
        closed = closed_form(kin, sub)
        if closed is not None:
            out[sub.name] = closed
            continue
        numeric = numeric_loop(kin, sub)
        if isinstance(numeric, str):
            raise _refused(sub, numeric)
        out[sub.name] = numeric
    return out


def check_size(kin: Kinematics, frames: list[str]) -> None:
    """Refuse a generation whose code would grow past :data:`MAX_STEPS`: each frame's function
    is its own unrolled walk from the base (what makes one frame's pose a few dozen
    instructions), so the code grows with the frames times their depth, quadratically in a
    long chain.

    Raises:
        ExportError: saying how many steps it would be and what to do.
    """
    model = kin.model
    depth: dict[int, int] = {BASE: 0}
    for i, j in model.tree:  # sorted by child: a parent's depth is known first
        depth[j] = depth[i] + 1
    total = sum(depth[model.frame[f].link] for f in frames) + len(model.links)  # + all_frames
    if total > MAX_STEPS:
        raise ExportError(
            f"{len(frames)} frames at depths up to {max(depth.values())} make {total} unrolled "
            f"steps of generated code, more than the {MAX_STEPS} cad2sim generates; choose the "
            f"frames you need (--frames F,...)"
        )


def loop_kinds(kin: Kinematics) -> dict[str, str]:
    """``"closed form"`` or ``"newton"`` per substructure, cheaply (no branch traced).

    Raises:
        ExportError: a substructure can be generated neither way, naming it and why.
    """
    out = {}
    for sub in kin.model.substructures:
        if closed_form(kin, sub) is not None:
            out[sub.name] = "closed form"
            continue
        why = why_not_numeric(kin, sub)
        if why is not None:
            raise _refused(sub, why)
        out[sub.name] = "newton"
    return out


def _refused(sub: Substructure, why: str) -> ExportError:
    forms = ", ".join(c.name for c in CLOSED_FORMS)
    return ExportError(
        f"substructure {sub.name} has no closed form ({forms}) to generate, and {why}"
    )


def closed_form(kin: Kinematics, sub: Substructure) -> dict[str, Expr] | None:
    """The substructure's passive variables as exact expressions of its input, if a closed
    form describes it."""
    view = kin.loop(sub.name).view
    builtin = {cls.name: cls for cls in CLOSED_FORMS}
    candidates = [builtin[sub.solver]] if sub.solver in builtin else list(CLOSED_FORMS)
    for cls in candidates:
        try:
            return cls(view).symbolic()
        except LoopSetupError:
            continue
    return None


def header(kin: Kinematics, frames: list[str], name: str) -> str:
    """The C header: a comment with the coordinates, limits, frames and source checksums, then
    the interface."""
    model = kin.model
    upper = name.upper()
    u = model.units
    lines = [
        f"/* Forward kinematics of {model.name}, generated by cad2sim {__version__}.",
        " * SI units: q in m and rad; poses are row-major 4x4 world transforms (m).",
        " * Coordinates (limits in the model's units):",
    ]
    for n, v in enumerate(model.coordinates):
        low, high = kin.limits[n]
        f = u.factor(v.quantity)
        text = (
            "free" if not np.isfinite(low) else f"{low / f:g}..{high / f:g} {u.symbol(v.quantity)}"
        )
        lines.append(f" *   q[{n}] {v.name} ({v.quantity}): {text}")
    lines.append(" * Frames: " + ", ".join(f"[{k}] {f}" for k, f in enumerate(frames)))
    for path, digest in zip(model.sources, model.digests, strict=True):
        lines.append(f" * Source {path.name}: sha256 {digest[:16]}")
    lines += [
        " */",
        f"#ifndef {upper}_KINEMATICS_H",
        f"#define {upper}_KINEMATICS_H",
        "",
        f"#define {upper}_DOF {kin.dof}",
        f"#define {upper}_NFRAMES {len(frames)}",
        "",
        "#ifdef __cplusplus",
        'extern "C" {',
        "#endif",
        "",
        f"extern const char *const {name}_coordinate_names[{upper}_DOF];",
        f"extern const char *const {name}_frame_names[{upper}_NFRAMES];",
        f"extern const double {name}_limits[{upper}_DOF][2];",
        f"int {name}_fk(const double q[], double T[][16]);",
        f"int {name}_fk_frame(const double q[], int frame, double T[16]);",
        f"int {name}_jacobian(const double q[], int frame, double J[]);",
        *(
            dynamics_declarations(name)
            if dynamics_supported(kin, loop_plans(kin))
            else [
                "",
                "/* No dynamics functions: a loop is solved by Newton's method here, and has no",
                " * closed-form second derivative; cad2sim's Python dynamics cover it. */",
            ]
        ),
        "",
        "#ifdef __cplusplus",
        "}",
        "#endif",
        "",
        "#endif",
        "",
    ]
    return "\n".join(lines)


def _cpp(
    kin: Kinematics, frames: list[str], name: str, loops: dict[str, dict[str, Expr] | NumericLoop]
) -> str:
    """The header-only C++17 file: the C code's statements in ``namespace <name>``, plus
    std::array overloads of fk, fk_frame and jacobian."""
    upper = name.upper()
    comment = header(kin, frames, name).split(" */", 1)[0] + " */"
    dof, count = kin.dof, len(frames)
    return "\n".join(
        [
            comment,
            "#pragma once",
            "#include <array>",
            "#include <cmath>",
            "#include <cstring>",
            "",
            f"namespace {name} {{",
            "",
            f"inline constexpr int {upper}_DOF = {dof};",
            f"inline constexpr int {upper}_NFRAMES = {count};",
            f"inline constexpr int NV = {len(kin.model.variables)};",
            f"inline constexpr int DV = {derivative_width(kin.model)};",
            source(kin, frames, name, loops, cpp=True),
            "using Pose = std::array<double, 16>;",
            f"using Configuration = std::array<double, {dof}>;",
            f"inline int fk(const Configuration &q, std::array<Pose, {count}> &T) {{",
            "    return fk(q.data(), reinterpret_cast<double (*)[16]>(T.data()));",
            "}",
            "inline int fk_frame(const Configuration &q, int frame, Pose &T) {",
            "    return fk_frame(q.data(), frame, T.data());",
            "}",
            f"inline int jacobian(const Configuration &q, int frame, std::array<double, "
            f"{6 * dof}> &J) {{",
            "    return jacobian(q.data(), frame, J.data());",
            "}",
            "",
            f"}}  // namespace {name}",
            "",
        ]
    )
