"""A path of configurations from a CSV file: what ``cad2sim view --path`` plays and
``cad2sim torques --path`` loads, converted to SI once, here.

One configuration per row, in the model's units unless a column says otherwise.  Without a
header the rows are the coordinates in order.  A header names the columns, in any order:

- every coordinate (``q_1_2``), optionally its rate ``q_1_2_dot`` and acceleration
  ``q_1_2_ddot`` (all coordinates or none), and optionally the time ``t`` (s);
- a unit in brackets overrides the model's: ``q_1_2 [rad]``, ``q_1_2_dot [deg/s]``,
  ``q_4_5_ddot [mm/s^2]``, ``t [ms]``.

Lines starting with ``#`` are comments.  Every problem is reported at once with the file, the
column or the rows.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cad2sim.ground import files
from cad2sim.ground.errors import InputError
from cad2sim.ground.text import inert, shown_name
from cad2sim.ground.transforms import Array
from cad2sim.ground.units import KINDS
from cad2sim.model.model import Model

TIME_UNITS = {"s": 1.0, "ms": 1e-3}
SUFFIXES = {"_dot": 1, "_ddot": 2}  # column name suffix -> order of the time derivative
PER = {0: "", 1: "/s", 2: "/s^2"}  # unit suffix of each order
_HEADER = re.compile(r"^\s*([^\[\]]*?)\s*(?:\[\s*([^\[\]]*?)\s*\])?\s*$")


@dataclass(frozen=True)
class MotionPath:
    """Configurations along a path, SI: ``q`` (N, dof); ``qd``/``qdd`` when the file gave them;
    ``time`` (N,) s when it had a ``t`` column (strictly increasing)."""

    q: Array
    qd: Array | None = None
    qdd: Array | None = None
    time: Array | None = None


MAX_ROWS = 1_000_000  # configurations of one path (16 min at 1 kHz): bounded memory
PATH_BYTES = 128 << 20  # a path file's size: a million rows of a dozen coordinates


def read_path(file: Path, model: Model) -> MotionPath:
    """The path in ``file`` for ``model``'s coordinates (see the module's description).

    Raises:
        InputError: the file cannot be read, its header or rows do not fit the model, or its
            time does not increase; every problem in one message.
    """
    where = inert(str(file))
    try:
        # a BOM allowed as frames.csv allows it; bounded so that its rows fit in memory
        text = files.read_text(file, PATH_BYTES, encoding="utf-8-sig")
    except files.UnreadableFileError as error:
        raise InputError(f"{where}: {error}") from None
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"{where}: cannot be read ({error})") from None
    lines = [(n, line.strip()) for n, line in enumerate(text.splitlines(), start=1)]
    lines = [(n, line) for n, line in lines if line and not line.startswith("#")]
    if len(lines) > MAX_ROWS + 1:
        raise InputError(
            f"{where}: {len(lines) - 1} rows, more than the {MAX_ROWS} configurations a path "
            "may hold: split it, or sample it more coarsely"
        )
    names = [v.name for v in model.coordinates]
    if lines and not _numeric(lines[0][1].split(",")[0]):
        columns = _columns(lines.pop(0)[1].split(","), model, where)
    else:
        columns = [(v.name, 0, model.units.factor(v.quantity)) for v in model.coordinates]
    rows, bad = [], []
    for n, line in lines:
        cells = line.split(",")
        if len(cells) != len(columns) or not all(_numeric(c) for c in cells):
            bad.append(n)
            continue
        rows.append([float(c) for c in cells])
    if bad or not rows:
        labels = [name + ("", "_dot", "_ddot")[order] for name, order, _ in columns]
        expected = f"rows of {len(columns)} numbers ({', '.join(labels)})"
        found = (
            f"lines {', '.join(map(str, bad[:5]))}{' ...' if len(bad) > 5 else ''} are not"
            if bad
            else "found none"
        )
        raise InputError(f"{where}: expected {expected}; {found}")
    values = np.array(rows)
    by_order: dict[int, Array] = {}
    for order in (0, 1, 2):
        picked = [k for k, (name, o, _) in enumerate(columns) if o == order and name != "t"]
        if picked:
            ordered = sorted(picked, key=lambda k: names.index(columns[k][0]))
            by_order[order] = values[:, ordered] * np.array([columns[k][2] for k in ordered])
    time = None
    if any(name == "t" for name, _, _ in columns):
        k = next(k for k, c in enumerate(columns) if c[0] == "t")
        time = values[:, k] * columns[k][2]
        steps = np.flatnonzero(np.diff(time) <= 0)
        if steps.size:
            first = lines[int(steps[0]) + 1][0]
            raise InputError(
                f"{where}: the time t must increase from row to row; it does not at line "
                f"{first}" + (f" and {steps.size - 1} more" if steps.size > 1 else "")
            )
    return MotionPath(by_order[0], by_order.get(1), by_order.get(2), time)


def _columns(header: list[str], model: Model, where: str) -> list[tuple[str, int, float]]:
    """Each header cell as (coordinate or "t", time-derivative order, SI factor); every problem
    with the header at once."""
    coordinate = {v.name: v for v in model.coordinates}
    problems, columns, seen = [], [], set()
    for cell in header:
        match = _HEADER.match(cell)
        label, unit = (match.group(1), match.group(2)) if match else (cell.strip(), None)
        shown = shown_name(cell.strip())
        if label in seen:
            problems.append(f"column {shown} is given twice")
            continue
        seen.add(label)
        if label in ("t", "time"):
            if unit is not None and unit not in TIME_UNITS:
                problems.append(
                    f"column {shown}: time in {', '.join(TIME_UNITS)}; found {shown_name(unit)}"
                )
                continue
            columns.append(("t", 0, TIME_UNITS[unit or "s"]))
            continue
        name, order = label, 0
        for suffix, n in SUFFIXES.items():
            if label.endswith(suffix) and label[: -len(suffix)] in coordinate:
                name, order = label[: -len(suffix)], n
        if name not in coordinate:
            problems.append(
                f"column {shown} is neither a coordinate ({', '.join(coordinate)}), a rate "
                f"(name_dot), an acceleration (name_ddot) nor the time t"
            )
            continue
        quantity, per = coordinate[name].quantity, PER[order]
        given = unit if unit is not None else model.units.symbol(quantity) + per
        known = {u + per: factor for u, factor in KINDS[quantity].items()}
        if given not in known:
            problems.append(
                f"column {shown}: a {quantity} in {', '.join(known)}; found {shown_name(given)}"
            )
            continue
        columns.append((name, order, known[given]))
    given_orders = {o: {n for n, oo, _ in columns if oo == o and n != "t"} for o in (0, 1, 2)}
    for order, present in given_orders.items():
        missing = [n for n in coordinate if n not in present]
        if (order == 0 or present) and missing:
            what = ("coordinates", "rates", "accelerations")[order]
            problems.append(
                f"the header lacks the {what} of {', '.join(missing)}"
                + ("" if order == 0 else f" (give all {len(coordinate)} or none)")
            )
    if given_orders[2] and not given_orders[1]:
        problems.append("accelerations (_ddot) are given without the rates (_dot)")
    if problems:
        raise InputError(f"{where}: " + "; ".join(problems))
    return columns


def _numeric(text: str) -> bool:
    try:
        return bool(np.isfinite(float(text)))
    except ValueError:
        return False
