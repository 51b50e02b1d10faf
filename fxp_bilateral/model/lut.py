"""The builder's look-up tables (:meth:`~.builder.GraphBuilder.lut`) written as graph nodes:
on a uniform grid (the index, TVAL, TDELTA, TFRAC) or on breakpoints (SEG and TVAL at the
segment)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from .graph import GraphError, Node, Op


@dataclass(frozen=True)
class LutSpec:
    """What a second reader of a table needs: the table nodes and constants the first
    :meth:`~.builder.GraphBuilder.lut` wrote (uniform: ``x0``/``k`` or "" and ``tab``;
    breakpoints: ``xs``, ``tab``, ``sl``, ``lo``, ``hi``)."""

    tab: str
    x0: str = ""
    k: str = ""
    xs: str = ""
    sl: str = ""
    lo: str = ""
    hi: str = ""


class GraphBuilder(Protocol):
    """What the tables need of :class:`~.builder.GraphBuilder` (no import cycle)."""

    group: str
    luts: dict[str, LutSpec]

    def _add(self, node: Node) -> str: ...

    def const(self, name: str, value: float, doc: str = "") -> str: ...

    def op(self, name: str, op: Op | str, *args: str, doc: str = "") -> str: ...


def write_lut(b: GraphBuilder, name: str, x: str, values: Sequence[float] | None,
              x_min: float | None, x_max: float | None, doc: str,
              breakpoints: Sequence[float] | None, table: str | None = None) -> str:
    """The nodes of :meth:`~.builder.GraphBuilder.lut` (its doc); returns ``name``."""
    if table is not None:
        if values is not None or x_min is not None or x_max is not None or breakpoints:
            raise GraphError(f"table {name}: table={table!r} reads that table's values and "
                             "grid; give no values, x_min, x_max or breakpoints")
        spec = b.luts.get(table)
        if spec is None:
            known = ", ".join(sorted(b.luts)) or "none yet"
            raise GraphError(f"table {name}: table={table!r} is not a look-up table written "
                             f"before it (lut() names so far: {known})")
        return _reads(b, name, x, spec, doc, f"of table {name} (reading {table}'s)")
    if values is None:
        raise GraphError(f"table {name}: give its values (or table= an earlier lut's name)")
    table_ = _table_values(name, "values", values)
    if breakpoints is not None:
        if x_min is not None or x_max is not None:
            raise GraphError(f"table {name}: give breakpoints or x_min and x_max, not both")
        xs = _table_values(name, "breakpoints", breakpoints)
        if len(xs) != len(table_):
            raise GraphError(f"table {name}: {len(xs)} breakpoints for {len(table_)} "
                             "values; give one breakpoint per value")
        bad = [i for i in range(1, len(xs)) if not xs[i - 1] < xs[i]]
        if bad:
            raise GraphError(f"table {name}: breakpoint {bad[0]} ({xs[bad[0]]:g}) is not "
                             f"above breakpoint {bad[0] - 1} ({xs[bad[0] - 1]:g}); give "
                             "strictly increasing breakpoints")
        if len(xs) > 2:
            return _segments(b, name, x, table_, xs, doc)
        x_min, x_max = xs
    if x_min is None or x_max is None:
        raise GraphError(f"table {name}: give x_min and x_max (a uniform grid) or "
                         "breakpoints")
    lo, hi = _finite(name, "x_min", x_min), _finite(name, "x_max", x_max)
    if not lo < hi:
        raise GraphError(f"table {name}: x_min = {lo:g} must be below x_max = {hi:g} (the "
                         "grid increases)")
    k = (len(table_) - 1) / (hi - lo)
    here = f"of table {name}"
    x0 = b.const(f"{name}_x0", lo, f"x_min {here}") if lo != 0.0 else ""
    kk = b.const(f"{name}_k", k, f"1/h, the grid step's inverse, {here}") if k != 1.0 else ""
    tab = _table(b, f"{name}_tab", table_, f"the {len(table_)} entries {here}")
    spec = LutSpec(tab, x0=x0, k=kk)
    b.luts[name] = spec
    return _reads(b, name, x, spec, doc, here)


def _reads(b: GraphBuilder, name: str, x: str, spec: LutSpec, doc: str, here: str) -> str:
    """One reader of a table: its index from ``x``, its reads and the interpolation."""
    if spec.xs:
        return _segment_reads(b, name, x, spec, doc, here)
    t = x
    if spec.x0:
        t = b.op(f"{name}_dx", Op.SUB, x, spec.x0, doc=f"x − x_min {here}")
    if spec.k:
        t = b.op(f"{name}_t", Op.MUL, t, spec.k, doc=f"grid position (x − x_min)/h {here}")
    tab = spec.tab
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
    spec = LutSpec(tv, xs=tx, sl=ts, lo=lo, hi=hi)
    b.luts[name] = spec
    return _segment_reads(b, name, x, spec, doc, here)


def _segment_reads(b: GraphBuilder, name: str, x: str, spec: LutSpec, doc: str, here: str
                   ) -> str:
    i = _read(b, f"{name}_i", Op.SEG, x, spec.xs,
              f"the segment of x {here}: the last breakpoint at or below x")
    xl = b.op(f"{name}_xl", Op.MAX, x, spec.lo, doc=f"x held at the first breakpoint {here}")
    xc = b.op(f"{name}_xc", Op.MIN, xl, spec.hi, doc=f"… and the last {here}")
    x0 = _read(b, f"{name}_x0", Op.TVAL, i, spec.xs,
               f"the breakpoint starting segment i {here}")
    v = _read(b, f"{name}_v", Op.TVAL, i, spec.tab, f"the value at the breakpoint {here}")
    s = _read(b, f"{name}_s", Op.TVAL, i, spec.sl, f"the slope of segment i {here}")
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


