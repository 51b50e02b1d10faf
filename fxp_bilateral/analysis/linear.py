"""The controller's discrete state-space model, read from its dataflow graph.

Every node of the graph is evaluated once, in graph order, as an affine form over the
controller's state (its registers), its inputs and 1. Registers (DELAY) are the states — a
primed register is a plain one-step delay here (its first-step rule only matters at k = 0);
CLAMP is taken in its linear region (identity); the I/O outputs are linear (no rounding).
A product needs one operand that is a constant expression (a form with only the constant
term), else the graph is not linear and :class:`~fxp_bilateral.errors.UserError` says which
node. Nothing here knows the controller's node names: any graph of these cells works.

A graph with nonlinear cells is linearized at an operating point (``at``: every node's value
there, from the float reference): a comparison or Boolean is the constant it has there, a
select takes the branch taken, abs the sign, sign the constant −1, 0 or 1 it has there
(slope 0), the segment of non-uniform breakpoints its index there, min and max the active
operand, a clamp that limits is the constant limit, a table read the entry and the step of
the grid point there and the fraction with slope 1 (0 when the index is clamped at an end) —
the table's local slope — and a product of two variables its first-order expansion a0·b +
b0·a − a0·b0.
``ControllerSS.linearized`` says what each nonlinear node was taken as.

    x_c[k+1] = A·x_c[k] + B·u[k]
    y[k]     = C·x_c[k] + D·u[k]        u = (ADC codes in graph order[, f_h, f_e]), y = DAC codes

With ``Sensing.IDEAL`` the nodes the graph declares as force estimates (``graph.estimates``)
are replaced by the true forces f_h (operator on master) and f_e (environment on slave),
which become two more inputs. States that no output depends on (structurally) are dropped:
the input–output behaviour is unchanged, and e.g. an unused observer does not show its modes.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum
from fractions import Fraction

import numpy as np

from ..errors import UserError
from ..fixedpoint.design import Design
from ..model.graph import BOOLEAN, TABLE_READS, Graph, Node, Op


class Sensing(StrEnum):
    """Force-sensing models: the graph's own estimators, or the true forces in their place."""

    OBSERVER = "observer"
    IDEAL = "ideal"


@dataclass(frozen=True)
class ControllerSS:
    """A discrete state-space model of the controller (module doc)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple[str, ...]  #: the registers kept, in graph order
    inputs: tuple[str, ...]  #: ADC-code inputs, then "f_h", "f_e" with ideal sensing
    outputs: tuple[str, ...]  #: DAC-code outputs
    sensing: Sensing
    #: the nonlinear nodes and what each was taken as at the operating point
    linearized: tuple[tuple[str, str], ...] = ()

    @property
    def n(self) -> int:
        return len(self.states)


def constant_values(graph: Graph, design: Design | None) -> dict[str, float]:
    """The constants' values: quantized as the design holds them (raw · LSB, round-half-even
    once), or exact (``design`` None)."""
    out: dict[str, float] = {}
    for n in graph.consts:
        assert n.value is not None
        if design is None:
            out[n.name] = float(n.value)
        else:
            out[n.name] = float(Fraction(design.const_raw[n.name]) * design.fx(n.name).lsb)
    return out


#: the cells that are not linear: linearized at an operating point
NONLINEAR = frozenset({Op.ABS, Op.SIGN, Op.MIN, Op.MAX, Op.SELECT}) | BOOLEAN | TABLE_READS


def is_linear(graph: Graph) -> bool:
    """Whether the graph has no cell that needs an operating point (module doc)."""
    return not any(n.op in NONLINEAR for n in graph)


def controller_ss(graph: Graph, consts: Mapping[str, float],
                  sensing: Sensing = Sensing.OBSERVER,
                  at: Mapping[str, float] | None = None) -> ControllerSS:
    """The graph as a linear state-space model (module doc), linearized at ``at`` where it
    has nonlinear cells."""
    sensing = Sensing(sensing)
    taken: list[tuple[str, str]] = []
    regs = [n.name for n in graph.delays]
    ins = [n.name for n in graph.inputs]
    est = dict(graph.estimates) if sensing is Sensing.IDEAL else {}
    if sensing is Sensing.IDEAL:
        missing = {"f_h", "f_e"} - set(est.values())
        if missing:
            raise UserError(f"ideal force sensing needs the graph to declare its estimate of "
                            f"{' and '.join(sorted(missing))} (graph.estimates)")
        ins += ["f_h", "f_e"]
    nx, nu = len(regs), len(ins)
    width = nx + nu + 1  # columns: states, inputs, constant term
    col = {name: i for i, name in enumerate(regs)} | {
        name: nx + i for i, name in enumerate(ins)}
    form: dict[str, np.ndarray] = {}

    def unit(i: int) -> np.ndarray:
        v = np.zeros(width)
        v[i] = 1.0
        return v

    def is_const(v: np.ndarray) -> bool:
        return not np.any(v[:-1])

    for n in graph:
        if n.name in est:  # ideal sensing: the true force in place of the estimate
            form[n.name] = unit(col[est[n.name]])
            continue
        if n.op is Op.INPUT:
            form[n.name] = unit(col[n.name])
        elif n.op is Op.CONST:
            form[n.name] = consts[n.name] * unit(width - 1)
        elif n.op is Op.DELAY:
            form[n.name] = unit(col[n.name])
        elif n.op is Op.TABLE:  # read only by the table cells, at the operating point
            form[n.name] = np.zeros(width)
        else:
            a = form[n.args[0]]
            b = form[n.args[1]] if len(n.args) > 1 else None
            if n.op is Op.ADD:
                assert b is not None
                form[n.name] = a + b
            elif n.op is Op.SUB:
                assert b is not None
                form[n.name] = a - b
            elif n.op is Op.NEG:
                form[n.name] = -a
            elif n.op is Op.CLAMP:
                lim = consts[n.args[1]]
                if at is not None and abs(at[n.args[0]]) > lim:
                    sign = 1.0 if at[n.args[0]] > 0 else -1.0
                    form[n.name] = sign * lim * unit(width - 1)
                    taken.append((n.name, f"limited at {sign * lim:+.6g}"))
                else:
                    form[n.name] = a  # the linear region
            elif n.op is Op.MUL:
                assert b is not None
                if is_const(a):
                    form[n.name] = a[-1] * b
                elif is_const(b):
                    form[n.name] = b[-1] * a
                elif at is not None:  # the product rule at the operating point
                    a0, b0 = at[n.args[0]], at[n.args[1]]
                    form[n.name] = a0 * b + b0 * a - a0 * b0 * unit(width - 1)
                    taken.append((n.name, f"product at {n.args[0]} = {a0:.6g}, "
                                          f"{n.args[1]} = {b0:.6g}"))
                else:
                    raise UserError(
                        f"node {n.name}: product of {n.args[0]} and {n.args[1]}, neither a "
                        "constant expression: the controller is not linear and has no "
                        "state-space model")
            elif n.op in NONLINEAR:
                if at is None:
                    raise UserError(f"node {n.name}: {n.op.value} is not linear; it has a "
                                    "state-space model only at an operating point (analyze "
                                    "takes each scenario's)")
                f, what = _linearized(graph, n, form, at, unit(width - 1))
                form[n.name] = f
                taken.append((n.name, what))
            else:  # pragma: no cover - every op is handled above
                raise ValueError(f"node {n.name}: unknown op {n.op}")
    nxt = np.array([form[graph[r].args[0]] for r in regs]).reshape(nx, width)
    out = np.array([form[o] for o in graph.outputs]).reshape(len(graph.outputs), width)
    keep = _needed_states(nxt[:, :nx], out[:, :nx])
    A = nxt[np.ix_(keep, keep)]
    B = nxt[keep, nx:nx + nu]
    C = out[:, keep]
    D = out[:, nx:nx + nu]
    return ControllerSS(A, B, C, D, tuple(regs[i] for i in keep), tuple(ins),
                        tuple(graph.outputs), sensing, tuple(taken))


def _linearized(graph: Graph, n: Node, form: Mapping[str, np.ndarray],
                at: Mapping[str, float], one: np.ndarray) -> tuple[np.ndarray, str]:
    """A nonlinear node's affine form at the operating point, and what it was taken as."""
    args = n.args
    if n.op in BOOLEAN:
        v = at[n.name]
        return v * one, f"{'true' if v else 'false'}"
    if n.op is Op.ABS:
        sign = -1.0 if at[args[0]] < 0 else 1.0
        return sign * form[args[0]], f"sign {'-' if sign < 0 else '+'}"
    if n.op is Op.SIGN:  # piecewise constant: slope 0 on either side of 0
        return at[n.name] * one, f"constant {at[n.name]:+.0f}"
    if n.op in (Op.MIN, Op.MAX):
        first = at[args[0]] <= at[args[1]] if n.op is Op.MIN else at[args[0]] >= at[args[1]]
        k = 0 if first else 1
        return form[args[k]], f"operand {args[k]}"
    if n.op is Op.SELECT:
        k = 1 if at[args[0]] else 2
        return form[args[k]], f"branch {args[k]} ({args[0]} {'true' if k == 1 else 'false'})"
    if n.op is Op.SEG:  # piecewise constant, like sign
        return at[n.name] * one, f"segment {at[n.name]:.0f}"
    if n.op not in TABLE_READS:  # every nonlinear op is taken above or here: no fall-through
        raise AssertionError(f"node {n.name}: no linearization of {n.op}")
    table = graph[args[1]].table
    assert table is not None
    if n.op is Op.TFRAC:
        t, f = at[args[0]], at[n.name]
        if 0.0 < t < len(table) - 1.0:
            return form[args[0]] - (t - f) * one, "fraction, slope 1"
        return f * one, "fraction, clamped at the table's end (slope 0)"
    return at[n.name] * one, (f"entry {at[n.name]:.6g}" if n.op is Op.TVAL else
                              f"step {at[n.name]:.6g} (the local slope per grid step)")


def _needed_states(A: np.ndarray, C: np.ndarray) -> list[int]:
    """States an output depends on, directly or through other states (structural)."""
    need = set(np.nonzero(np.any(C != 0, axis=0))[0].tolist())
    todo = list(need)
    while todo:
        i = todo.pop()
        for j in np.nonzero(A[i] != 0)[0].tolist():
            if j not in need:
                need.add(j)
                todo.append(j)
    return sorted(need)
