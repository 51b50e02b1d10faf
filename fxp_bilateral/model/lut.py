"""The builder's look-up tables (:meth:`~.builder.GraphBuilder.lut`) written as graph nodes:
on a uniform grid (the index, TVAL, TDELTA, TFRAC) or on breakpoints (SEG and TVAL at the
segment)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

from .graph import GraphError, Node, Op


class GraphBuilder(Protocol):
    """What the tables need of :class:`~.builder.GraphBuilder` (no import cycle)."""

    group: str

    def _add(self, node: Node) -> str: ...

    def const(self, name: str, value: float, doc: str = "") -> str: ...

    def op(self, name: str, op: Op | str, *args: str, doc: str = "") -> str: ...


def write_lut(b: GraphBuilder, name: str, x: str, values: Sequence[float],
              x_min: float | None, x_max: float | None, doc: str,
              breakpoints: Sequence[float] | None) -> str:
    """The nodes of :meth:`~.builder.GraphBuilder.lut` (its doc); returns ``name``."""
    table = _table_values(name, "values", values)
    if breakpoints is not None:
        if x_min is not None or x_max is not None:
            raise GraphError(f"table {name}: give breakpoints or x_min and x_max, not both")
        xs = _table_values(name, "breakpoints", breakpoints)
        if len(xs) != len(table):
            raise GraphError(f"table {name}: {len(xs)} breakpoints for {len(table)} "
                             "values; give one breakpoint per value")
        bad = [i for i in range(1, len(xs)) if not xs[i - 1] < xs[i]]
        if bad:
            raise GraphError(f"table {name}: breakpoint {bad[0]} ({xs[bad[0]]:g}) is not "
                             f"above breakpoint {bad[0] - 1} ({xs[bad[0] - 1]:g}); give "
                             "strictly increasing breakpoints")
        if len(xs) > 2:
            return _segments(b, name, x, table, xs, doc)
        x_min, x_max = xs
    if x_min is None or x_max is None:
        raise GraphError(f"table {name}: give x_min and x_max (a uniform grid) or "
                         "breakpoints")
    lo, hi = _finite(name, "x_min", x_min), _finite(name, "x_max", x_max)
    if not lo < hi:
        raise GraphError(f"table {name}: x_min = {lo:g} must be below x_max = {hi:g} (the "
                         "grid increases)")
    k = (len(table) - 1) / (hi - lo)
    here = f"of table {name}"
    t = x
    if lo != 0.0:
        x0 = b.const(f"{name}_x0", lo, f"x_min {here}")
        t = b.op(f"{name}_dx", Op.SUB, x, x0, doc=f"x − x_min {here}")
    if k != 1.0:
        kk = b.const(f"{name}_k", k, f"1/h, the grid step's inverse, {here}")
        t = b.op(f"{name}_t", Op.MUL, t, kk, doc=f"grid position (x − x_min)/h {here}")
    tab = _table(b, f"{name}_tab", table, f"the {len(table)} entries {here}")
    v = _read(b, f"{name}_v", Op.TVAL, t, tab, f"entry at the grid point below {here}")
    d = _read(b, f"{name}_d", Op.TDELTA, t, tab, f"step to the next entry {here}")
    f = _read(b, f"{name}_f", Op.TFRAC, t, tab, f"fraction between the grid points {here}")
    p = b.op(f"{name}_p", Op.MUL, d, f, doc=f"interpolated part {here}")
    return b.op(name, Op.ADD, v, p, doc=doc or f"look-up table {name}: v + d·f")


def _segments(b: GraphBuilder, name: str, x: str, table: tuple[float, ...],
              xs: tuple[float, ...], doc: str) -> str:
    """The table on breakpoints (:meth:`~.builder.GraphBuilder.lut`): v_i + s_i·(xc − x_i)."""
    here = f"of table {name}"
    n = len(xs)
    slopes = tuple((table[i + 1] - table[i]) / (xs[i + 1] - xs[i]) for i in range(n - 1))
    if not all(math.isfinite(s) and abs(s) < 2.0**100 for s in slopes):
        raise GraphError(f"table {name}: a slope beyond 2^100 (breakpoints too close for "
                         "their values); rescale them")
    tx = _table(b, f"{name}_xs", xs, f"the {n} breakpoints {here}")
    tv = _table(b, f"{name}_tab", table, f"the {n} values {here}")
    ts = _table(b, f"{name}_sl", (*slopes, slopes[-1]),
                f"the slope of each segment {here} (the last repeated)")
    lo = b.const(f"{name}_lo", xs[0], f"the first breakpoint {here}")
    hi = b.const(f"{name}_hi", xs[-1], f"the last breakpoint {here}")
    i = _read(b, f"{name}_i", Op.SEG, x, tx,
              f"the segment of x {here}: the last breakpoint at or below x")
    xl = b.op(f"{name}_xl", Op.MAX, x, lo, doc=f"x held at the first breakpoint {here}")
    xc = b.op(f"{name}_xc", Op.MIN, xl, hi, doc=f"… and the last {here}")
    x0 = _read(b, f"{name}_x0", Op.TVAL, i, tx, f"the breakpoint starting segment i {here}")
    v = _read(b, f"{name}_v", Op.TVAL, i, tv, f"the value at the breakpoint {here}")
    s = _read(b, f"{name}_s", Op.TVAL, i, ts, f"the slope of segment i {here}")
    dx = b.op(f"{name}_dx", Op.SUB, xc, x0, doc=f"x past the breakpoint {here}")
    p = b.op(f"{name}_p", Op.MUL, s, dx, doc=f"interpolated part {here}")
    return b.op(name, Op.ADD, v, p, doc=doc or f"look-up table {name}: v + s·dx")


def _table(b: GraphBuilder, name: str, table: tuple[float, ...], doc: str) -> str:
    return b._add(Node(name, Op.TABLE, table=table, group="const", doc=doc))


def _read(b: GraphBuilder, name: str, op: Op, t: str, tab: str, doc: str) -> str:
    """A read of table ``tab`` at index ``t`` (TVAL, TDELTA, TFRAC, SEG) in the builder's
    group."""
    return b._add(Node(name, op, (t, tab), group=b.group, doc=doc))


def _table_values(name: str, key: str, values: Sequence[float]) -> tuple[float, ...]:
    """A table's values or breakpoints as finite floats below 2^100 (≥ 2 of them)."""
    try:
        table = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise GraphError(f"table {name}: {key} must be numbers") from None
    if len(table) < 2:
        raise GraphError(f"table {name}: give at least 2 {key} (the two ends), not "
                         f"{len(table)}")
    bad = [i for i, v in enumerate(table) if not math.isfinite(v)]
    if bad:
        raise GraphError(f"table {name}: {key[:-1]} {bad[0]} is {table[bad[0]]}, not finite; "
                         "give finite numbers")
    if max(abs(v) for v in table) >= 2.0**100:
        raise GraphError(f"table {name}: {key} beyond 2^100 in magnitude; rescale them")
    return table


def _finite(name: str, key: str, v: float) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise GraphError(f"table {name}: {key} = {v!r} is not a number") from None
    if not math.isfinite(x):
        raise GraphError(f"table {name}: {key} = {x} is not finite")
    return x


