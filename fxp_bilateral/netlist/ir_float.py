"""The float reference's cell programs: every operation node of a graph lowered once into
primitives on float64 values — the composite cells (clamp, abs, sign, min/max, the table's
index, the segment of non-uniform breakpoints) built by the same lowerings as :mod:`.ir`'s
(:mod:`.compose`), without words, alignment or quantization — which the float engines
render (engines/program.py).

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
from . import compose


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


#: the comparison operators' float op names
_CMP_NAME = {"<": "lt", "<=": "le", ">": "gt", ">=": "ge", "==": "eq", "!=": "ne"}


class _Emit:
    """The composites' primitives (:mod:`.compose`) on float64 values: comparisons and gates
    give 1.0 / 0.0, literals are floats."""

    def __init__(self, node: str, out: list[FPrim]) -> None:
        self.node, self.out = node, out

    def apply(self, op: str, dst: str | FRef, *args: FRef) -> FRef:
        """dst = op(args) (:data:`FLOAT_OPS`), a new temporary when ``dst`` is a tag."""
        t = FTmp(dst, self.node) if isinstance(dst, str) else dst
        assert isinstance(t, (FTmp, FVal))
        self.out.append(FOp(op, t, args))
        return t

    def neg(self, dst: str | FRef, a: FRef) -> FRef:
        return self.apply("neg", dst, a)

    def cmp(self, dst: str | FRef, op: str, a: FRef, b: FRef) -> FRef:
        return self.apply(_CMP_NAME[op], dst, a, b)

    def select(self, dst: str | FRef, cond: FRef, a: FRef, b: FRef) -> FRef:
        return self.apply("select", dst, cond, a, b)

    def gate(self, dst: str | FRef, op: str, a: FRef, b: FRef) -> FRef:
        return self.apply(op, dst, a, b)

    def lit(self, value: float, like: FRef) -> FRef:
        return FLit(float(value))

    def report(self, cond: FRef) -> None:
        self.out.append(FReport(cond))


def _operation(graph: Graph, n: Node, args: tuple[FRef, ...], e: FTmp | FVal
               ) -> list[FPrim]:
    op, name = n.op, n.name
    if op in _PLAIN:
        return [FOp(_PLAIN[op], e, args)]
    out: list[FPrim] = []
    x, a = _Emit(name, out), args[0]
    if op is Op.CLAMP:
        compose.clamp(x, a, args[1], e)
    elif op is Op.ABS:
        compose.absolute(x, a, e)
    elif op is Op.SIGN:
        compose.sign(x, a, e)
    elif op in (Op.MIN, Op.MAX):
        compose.min_max(x, a, args[1], e, op is Op.MIN)
    elif op is Op.SEG:  # on the exact breakpoints
        xs = graph[n.args[1]].table
        assert xs is not None and len(xs) >= 3
        compose.segment(x, a, xs, e)
    elif op in (Op.TVAL, Op.TDELTA, Op.TFRAC):
        table = graph[n.args[1]].table
        assert table is not None
        N = len(table)

        def grid(tc: FRef) -> FRef:
            return x.apply("floor", "g0", tc)

        tc, gi = compose.table_index(x, a, N - 1.0, N - 2.0, grid)
        out.append(FOp("sub", e, (tc, gi)) if op is Op.TFRAC
                   else FRom(e, n.args[1], op is Op.TDELTA, gi))
    else:
        raise AssertionError(f"no float lowering of {op}")  # every op is lowered above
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
