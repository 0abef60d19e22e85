"""The ``auto`` solver: Newton's method on a substructure's closure equations, on the CAD branch.

Newton converges to the solution nearest its start, so the start decides the branch.  Starts come
from continuation from the CAD zero configuration, which is an assembled solution on the branch
the designer drew:

- one input: the solution is traced once, in small steps from the zero configuration to both
  ends of the input's range (limits, or a full turn for an unlimited revolute input), with step
  halving where Newton struggles or the solution jumps.  Every query then starts from that table
  (linear interpolation), two or three Newton steps away from the answer;
- several inputs: each configuration is reached from the zero configuration along a straight line
  in input space, in steps, all configurations of a batch at once.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from cad2sim.ground.transforms import Array
from cad2sim.kinematics.loops.closure import LoopClosure

CONVERGED = 1e-13  # weighted residual (rad, or m per loop length) taken as zero
ANGLE_STEP = math.radians(0.5)  # continuation step of an angle input
MULTI_STEP = math.radians(2.0)  # homotopy step for several inputs (weighted units)
JUMP = 0.25  # a corrector move larger than this (weighted) is a branch jump


class AutoSolver:
    """General numeric solver for any substructure of the supported joint types."""

    name = "auto"

    def __init__(self, closure: LoopClosure):
        self.closure = closure
        self._table: tuple[Array, Array, Array, Array | None] | None = None
        input_variable = [
            v for j in closure.joints for v in j.variables if v.name in closure.inputs
        ]
        self._input_quantities = [v.quantity for v in input_variable]
        limits = {v.name: j.limits[v.k] for j in closure.joints for v in j.variables}
        self._input_limits = [limits[name] for name in closure.inputs]

    def solve(self, inputs: Array) -> Array:
        """Passive variables (N, m) for inputs (N, k): Newton's last iterate, which cad2sim then
        checks against the closure equations like any solver's answer."""
        if inputs.shape[1] == 1:
            x, _ = self.newton(inputs, self._table_start(inputs[:, 0]), iterations=12)
        else:
            x, _ = self._homotopy(inputs)
        return x

    def newton(self, inputs: Array, start: Array, iterations: int) -> tuple[Array, Array]:
        """Newton from ``start`` (N, m); returns the passive variables and which rows converged.

        The Jacobian is evaluated afresh every third step and reused in between (the chord
        method): from a close start one fresh Jacobian and a few cheap residuals reach 1e-13.
        """
        c = self.closure
        n = inputs.shape[0]
        x = c.local(inputs, start)
        active = np.isfinite(start).all(axis=1) & np.isfinite(inputs).all(axis=1)
        done = np.zeros(n, dtype=bool)
        w_passive = c.column_weight[c.passive_index]
        A = np.zeros((n, c.constraints.shape[1], len(c.passive)))
        for iteration in range(iterations + 1):
            rows = np.flatnonzero(active & ~done)
            if rows.size == 0:
                break
            fresh = iteration % 3 == 0
            if fresh:
                e, J = c.residual_and_jacobian(x[rows])
            else:
                e = c.residual(x[rows])
            r = (e * c.row_weight) @ c.constraints
            closed = np.abs(r).max(axis=1, initial=0.0) < CONVERGED
            done[rows[closed]] = True
            if fresh:
                A[rows] = np.einsum("ir,nij->nrj", c.constraints, c.weigh(J)[:, :, c.passive_index])
            rows, r = rows[~closed], r[~closed]
            if rows.size == 0:
                break
            step = _solve(A[rows], -r)
            scale = np.maximum(np.abs(step).max(axis=1) / JUMP, 1.0)  # cap wild steps
            x[rows[:, None], c.passive_index] += (step / scale[:, None]) * w_passive
        return x[:, c.passive_index], done

    def _within_tolerance(self, inputs: Array, passive: Array) -> NDArray[np.bool_]:
        """Rows that close as well as the CAD's frames agree (redundant equations included)."""
        return self.closure.closes(self.closure.gaps(inputs, passive))

    # --- one input: a traced table of the branch -------------------------------------------
    @property
    def input_range(self) -> tuple[str, tuple[float, float] | None]:
        """The one input's quantity and limits (None: unlimited), as the table uses them."""
        return self._input_quantities[0], self._input_limits[0]

    def branch(self) -> tuple[Array, Array, Array, Array | None]:
        """The traced branch of a one-input substructure: input grid (G,), passive values and
        their slopes (G, m), and, for an unlimited revolute input traced over a whole turn,
        what the passive variables gain per turn (m,) — the table Newton starts from (the
        generated C prints it)."""
        return self._branch_table()

    def _table_start(self, u: Array) -> Array:
        grid, values, slopes, per_turn = self._branch_table()
        turns = None
        if per_turn is not None:  # unlimited revolute input: periodic over one turn
            turns = np.floor((u + math.pi) / (2 * math.pi))
            u = u - 2 * math.pi * turns
        elif self._input_quantities[0] == "angle" and self._input_limits[0] is None:
            # a turn more or less is the same pose: move u into the traced range where it fits
            shift = 2 * math.pi * np.ceil((grid[0] - u) / (2 * math.pi))
            u = np.where((u + shift >= grid[0]) & (u + shift <= grid[-1]), u + shift, u)
        start = _hermite(grid, values, slopes, u)
        return start if turns is None else start + turns[:, None] * per_turn

    def _branch_table(self) -> tuple[Array, Array, Array, Array | None]:
        if self._table is None:
            self._table = self._trace()
        return self._table

    def _trace(self) -> tuple[Array, Array, Array, Array | None]:
        c = self.closure
        quantity, limit = self._input_quantities[0], self._input_limits[0]
        periodic = quantity == "angle" and limit is None
        if limit is not None:
            lower, upper = limit
        elif periodic:
            lower, upper = -math.pi, math.pi
        else:
            lower, upper = -4 * c.length, 4 * c.length
        step = ANGLE_STEP if quantity == "angle" else c.length / 100
        zero = np.zeros(len(c.passive))
        up = self._march(0.0, zero, min(max(upper, 0.0), upper), step)
        down = self._march(0.0, zero, max(min(lower, 0.0), lower), -step)
        grid = np.array([u for u, _ in down[::-1]] + [u for u, _ in up[1:]])
        values = np.array([x for _, x in down[::-1]] + [x for _, x in up[1:]])
        per_turn = None
        if periodic and grid[0] <= -math.pi + 1e-9 and grid[-1] >= math.pi - 1e-9:
            jump = values[-1] - values[0]
            angles = np.array(
                [
                    v.quantity == "angle"
                    for j in c.joints
                    for v in j.variables
                    if v.name in c.passive
                ]
            )
            per_turn = np.where(angles, 2 * math.pi * np.round(jump / (2 * math.pi)), 0.0)
        return grid, values, self._slopes(grid, values), per_turn

    def _slopes(self, grid: Array, values: Array) -> Array:
        """dx/du along the table, by the implicit function theorem, for Hermite interpolation."""
        return self.closure.passive_derivative(grid[:, None], values)[:, :, 0]

    def _march(self, u: float, x: Array, end: float, step: float) -> list[tuple[float, Array]]:
        """Trace the branch from (u, x) towards ``end``; stop where it cannot be assembled."""
        points = [(u, x)]
        last: tuple[float, Array] | None = None
        w = self.closure.column_weight[self.closure.passive_index]
        direction = math.copysign(1.0, step)
        while (end - u) * direction > 1e-15:
            h = step
            while True:
                target = u + h if (end - u - h) * direction > 0 else end
                # secant predictor along the traced branch
                guess = x if last is None else x + (x - last[1]) * (target - u) / (u - last[0])
                u_new = np.array([[target]])
                new, done = self.newton(u_new, guess[None], iterations=8)
                closed = done[0] and self._within_tolerance(u_new, new)[0]
                if closed and np.abs((new[0] - guess) / w).max() < JUMP:
                    break
                h /= 2
                if abs(h) < abs(step) / 64:
                    return points  # the end of the branch: the input's reachable range
            last, u, x = (u, x), target, new[0]
            points.append((u, x))
        return points

    # --- several inputs: straight-line homotopy from zero ------------------------------------
    def _homotopy(self, inputs: Array) -> tuple[Array, Array]:
        c = self.closure
        w_inputs = c.column_weight[c.input_index]
        size = np.abs(inputs / w_inputs).max(initial=0.0)
        steps = max(1, math.ceil(size / MULTI_STEP))
        x = np.zeros((len(inputs), len(c.passive)))
        ok = np.ones(len(inputs), dtype=bool)
        for k in range(1, steps + 1):
            x, closed = self.newton(inputs * (k / steps), x, iterations=8 if k < steps else 12)
            ok &= np.logical_or(closed, k == steps)  # the caller checks the last step's answer
        x[~ok] = np.nan
        return x, ok


def _solve(A: Array, b: Array) -> Array:
    """Batched least-squares solution of A x = b, robust where some A are singular."""
    try:
        return np.asarray(np.linalg.solve(A, b[..., None])[..., 0], dtype=np.float64)
    except np.linalg.LinAlgError:
        return np.einsum("nij,nj->ni", np.linalg.pinv(A), b)


def _hermite(grid: Array, values: Array, slopes: Array, u: Array) -> Array:
    """Cubic Hermite interpolation of a traced branch; clamped to its ends outside."""
    u = np.clip(u, grid[0], grid[-1])
    k = np.clip(np.searchsorted(grid, u) - 1, 0, max(len(grid) - 2, 0))
    if len(grid) < 2:
        return np.repeat(values[:1], len(u), axis=0)
    h = (grid[k + 1] - grid[k])[:, None]
    t = ((u - grid[k])[:, None]) / h
    t2, t3 = t * t, t * t * t
    return (
        (2 * t3 - 3 * t2 + 1) * values[k]
        + (t3 - 2 * t2 + t) * h * slopes[k]
        + (-2 * t3 + 3 * t2) * values[k + 1]
        + (t3 - t2) * h * slopes[k + 1]
    )
