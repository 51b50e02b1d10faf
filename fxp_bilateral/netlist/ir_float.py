"""The float reference's cell programs: every operation node of a graph lowered once into
primitives on float64 values — the composite cells lowered as :mod:`.ir` lowers them (clamp,
abs, min/max, the table's index), without words, alignment or quantization — which the
float engines render (engines/program.py); the segment of non-uniform breakpoints as the
same tree of selects.

A primitive is :class:`FOp` (an operation of :data:`FLOAT_OPS` on one to three values),
:class:`FRom` (a table's entries or steps at an index), :class:`FOut` (an output code: the
float DAC model, round half up and saturate) or :class:`FReport` (a clamp limited its
operand). Values are graph nodes (:class:`FVal`), temporaries ``<tag>_<node>``
(:class:`FTmp`) or literals (:class:`FLit`).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

from ..model.graph import SOURCES, Graph, Node, Op


@dataclass(frozen=True)
class FVal:
    name: str


@dataclass(frozen=True)
class FTmp:
    tag: str
    cell: str

    @property
    def name(self) -> str:
        return f"{self.tag}_{self.cell}"


@dataclass(frozen=True)
class FLit:
    value: float


FRef = FVal | FTmp | FLit

#: the float operations (and how many values each reads)
FLOAT_OPS: dict[str, int] = {"add": 2, "sub": 2, "mul": 2, "neg": 1, "select": 3, "lt": 2,
                             "le": 2, "gt": 2, "ge": 2, "eq": 2, "ne": 2, "and": 2, "or": 2,
                             "not": 1, "floor": 1}


@dataclass(frozen=True)
class FOp:
    """dst = op(args): sums, products, negation, select (cond, a, b), comparisons and gates
    (1.0 / 0.0), floor."""

    op: str
    dst: FTmp | FVal
    args: tuple[FRef, ...]

    def __post_init__(self) -> None:
        assert FLOAT_OPS.get(self.op) == len(self.args), (self.op, self.args)


@dataclass(frozen=True)
class FRom:
    """dst = entry ``index`` of a table's entries (``steps`` False) or of its steps (entry
    i + 1 − entry i)."""

    dst: FTmp | FVal
    table: str
    steps: bool
    index: FRef


@dataclass(frozen=True)
class FOut:
    """dst (an output code) = a rounded half up and saturated to lo … hi (the float DAC
    model)."""

    dst: FVal
    a: FRef
    lo: int
    hi: int


@dataclass(frozen=True)
class FReport:
    cond: FRef


FPrim = FOp | FRom | FOut | FReport

_CMP = {Op.LT: "lt", Op.LE: "le", Op.GT: "gt", Op.GE: "ge", Op.EQ: "eq", Op.NE: "ne"}
_PLAIN = {Op.ADD: "add", Op.SUB: "sub", Op.MUL: "mul", Op.NEG: "neg", Op.SELECT: "select",
          Op.AND: "and", Op.OR: "or", Op.NOT: "not", **_CMP}


def program(graph: Graph, n: Node) -> tuple[FPrim, ...]:
    """The float primitives of operation node ``n``: its value, then (an output code) the
    DAC model."""
    args: tuple[FRef, ...] = tuple(FVal(a) for a in n.args if graph[a].op is not Op.TABLE)
    quantize = n.io is not None and n.io.float_quantize
    me = FVal(n.name)
    out = FTmp("e", n.name) if quantize else me
    prims = _operation(graph, n, args, out)
    if quantize:
        assert n.io is not None
        half = 2 ** (n.io.bits - 1)
        prims.append(FOut(me, out, -half, half - 1))
    return tuple(prims)


def _operation(graph: Graph, n: Node, args: tuple[FRef, ...], e: FTmp | FVal
               ) -> list[FPrim]:
    op, name = n.op, n.name
    if op in _PLAIN:
        return [FOp(_PLAIN[op], e, args)]
    a = args[0]
    if op is Op.CLAMP:
        b = args[1]
        nl, gt, lt, lw, lim = (FTmp(t, name) for t in ("nl", "gt", "lt", "lw", "lim"))
        return [FOp("neg", nl, (b,)), FOp("gt", gt, (a, b)), FOp("lt", lt, (a, nl)),
                FOp("select", lw, (lt, nl, a)), FOp("select", e, (gt, b, lw)),
                FOp("or", lim, (gt, lt)), FReport(lim)]
    if op is Op.ABS:
        na, lt = FTmp("na", name), FTmp("lt", name)
        return [FOp("neg", na, (a,)), FOp("lt", lt, (a, FLit(0.0))),
                FOp("select", e, (lt, na, a))]
    if op is Op.SIGN:
        gt, lt, sp = FTmp("gt", name), FTmp("lt", name), FTmp("sp", name)
        return [FOp("gt", gt, (a, FLit(0.0))), FOp("lt", lt, (a, FLit(0.0))),
                FOp("select", sp, (gt, FLit(1.0), FLit(0.0))),
                FOp("select", e, (lt, FLit(-1.0), sp))]
    if op in (Op.MIN, Op.MAX):
        b, lt = args[1], FTmp("lt", name)
        first, second = (a, b) if op is Op.MIN else (b, a)
        return [FOp("lt", lt, (a, b)), FOp("select", e, (lt, first, second))]
    if op is Op.SEG:
        return _segment(graph, n, a, e)
    if op in (Op.TVAL, Op.TDELTA, Op.TFRAC):
        table = graph[n.args[1]].table
        assert table is not None
        N = len(table)
        ln, tl, gl, tc, g0, gt, gi = (FTmp(t, name) for t in ("ln", "tl", "gl", "tc", "g0",
                                                             "gt", "gi"))
        out: list[FPrim] = [
            FOp("lt", ln, (a, FLit(0.0))), FOp("select", tl, (ln, FLit(0.0), a)),
            FOp("gt", gl, (tl, FLit(N - 1.0))), FOp("select", tc, (gl, FLit(N - 1.0), tl)),
            FOp("floor", g0, (tc,)), FOp("gt", gt, (g0, FLit(N - 2.0))),
            FOp("select", gi, (gt, FLit(N - 2.0), g0))]
        if op is Op.TFRAC:
            return [*out, FOp("sub", e, (tc, gi))]
        return [*out, FRom(e, n.args[1], op is Op.TDELTA, gi)]
    raise AssertionError(f"no float lowering of {op}")  # every op is lowered above


def _segment(graph: Graph, n: Node, a: FRef, e: FTmp | FVal) -> list[FPrim]:
    """The segment of ``a`` among the breakpoints: the comparisons and the tree of selects
    of :mod:`.ir`, on the exact breakpoints."""
    xs = graph[n.args[1]].table
    assert xs is not None and len(xs) >= 3
    ge = {j: FTmp(f"ge{j}", n.name) for j in range(1, len(xs) - 1)}
    out: list[FPrim] = [FOp("ge", ge[j], (a, FLit(xs[j]))) for j in ge]

    def tree(lo: int, hi: int, dst: FTmp | FVal) -> FRef:
        if lo == hi:
            return FLit(float(lo))
        m = (lo + hi + 1) // 2
        up = tree(m, hi, FTmp(f"su{m}", n.name))
        down = tree(lo, m - 1, FTmp(f"sl{m}", n.name))
        out.append(FOp("select", dst, (ge[m], up, down)))
        return dst

    tree(0, len(xs) - 2, e)
    return out


_lowered: dict[int, tuple[weakref.ref[Graph], tuple[tuple[str, tuple[FPrim, ...]], ...]]] = {}


def programs(graph: Graph) -> tuple[tuple[str, tuple[FPrim, ...]], ...]:
    """(node, primitives) of every operation node, in graph order (lowered once per graph
    object)."""
    key = id(graph)
    hit = _lowered.get(key)
    if hit is not None and hit[0]() is graph:
        return hit[1]
    progs = tuple((n.name, program(graph, n)) for n in graph if n.op not in SOURCES)
    _lowered[key] = (weakref.ref(graph, lambda _r: _lowered.pop(key, None)), progs)
    return progs
