"""The controller's dataflow graph: a small, flat, immutable netlist.

Every reader — the float engine, the bit-accurate engine, range analysis, the sweep and each
code generator — walks this one graph, so the targets cannot drift apart.

Cells (``Op``) and what they compute, exactly, before the node's own quantization:

========  ============  ============================================================
op        operands      exact result
========  ============  ============================================================
INPUT     —             an I/O value (ADC code), given per step
CONST     —             ``value`` (a real number; quantized once to the node's type);
                        with ``axis_values`` one value per axis of an ``[axes] n`` device
                        (``value`` is axis 0's): a small ROM indexed by the axis
TABLE     —             ``table`` (real numbers on a uniform grid; quantized once, like
                        constants, to the node's type): read only by TVAL, TDELTA, TFRAC
DELAY     src           src's value of the previous step (a state register, same type as
                        src, reset to 0; with ``prime`` it outputs src's current value on
                        the first step: x[k−1] = x[k], no start-up kick)
ADD       a, b          a + b
SUB       a, b          a − b
NEG       a             −a
MUL       a, b          a · b
CLAMP     a, lim        min(max(a, −lim), lim)   (lim is a constant > 0)
ABS       a             |a|
SIGN      a             −1, 0 or +1 as a < 0, a = 0, a > 0 (an exact integer)
MIN, MAX  a, b          min(a, b), max(a, b)
SELECT    c, a, b       a where the Boolean c is true, else b (LabVIEW Select)
LT … NE   a, b          a < b, a ≤ b, a > b, a ≥ b, a = b, a ≠ b: a Boolean
AND, OR   p, q          p ∧ q, p ∨ q of Booleans: a Boolean
NOT       p             ¬p: a Boolean
TVAL      t, tab        tab[i], i = min(floor(clamp(t, 0, N−1)), N−2), N = len(tab)
TDELTA    t, tab        tab[i+1] − tab[i]
TFRAC     t, tab        clamp(t, 0, N−1) − i, in [0, 1]
SEG       t, xs         the segment of t among the breakpoints xs (N ≥ 3, strictly
                        increasing): the largest i ≤ N − 2 with xs[i] ≤ t, 0 below xs[1]
                        (an exact integer)
========  ============  ============================================================

TVAL, TDELTA and TFRAC are the parts of the builder's interpolating look-up table
(:meth:`~fxp_bilateral.model.builder.GraphBuilder.lut`): y = TVAL + TDELTA · TFRAC; on
non-uniform breakpoints SEG finds the segment and TVAL reads the breakpoint, the value and
the slope there (y = v + s · (clamp(x) − x_i)).

Booleans (LabVIEW Boolean, one bit: 0 false, 1 true) are the results of the comparisons
and of AND, OR, NOT, and registers of them; they have no fixed-point type, no range and do
not quantize. Every other operation is *numeric*.

Width rules for the bit-accurate engine (fraction bits F, integer value raw·2^−F): ADD, SUB,
CLAMP, MIN, MAX, SELECT and the comparisons align their numeric operands to F = max(Fa, Fb);
MUL gives F = Fa + Fb; NEG and ABS keep F; SIGN gives F = 0; TVAL and TDELTA have the
table's F, TFRAC the index's. The exact result is then rounded to the node's fraction bits
and fitted to its word length by the node's overflow mode. DELAY, INPUT, CONST and TABLE
nodes do not quantize (a register holds its source's type; I/O nodes have a fixed type).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from enum import EnumMeta, StrEnum
from typing import Any


class _OpType(EnumMeta):
    """An unknown op (``Op.SGN``) names the valid ones, as the string form does."""

    def __getattr__(cls, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        members = cls.__dict__.get("_member_map_", {})
        raise AttributeError(f"Op has no member {name!r}; the ops are: "
                             + ", ".join(members))


class Op(StrEnum, metaclass=_OpType):
    INPUT = "input"
    CONST = "const"
    TABLE = "table"
    DELAY = "delay"
    ADD = "add"
    SUB = "sub"
    NEG = "neg"
    MUL = "mul"
    CLAMP = "clamp"
    ABS = "abs"
    SIGN = "sign"
    MIN = "min"
    MAX = "max"
    SELECT = "select"
    LT = "lt"
    LE = "le"
    GT = "gt"
    GE = "ge"
    EQ = "eq"
    NE = "ne"
    AND = "and"
    OR = "or"
    NOT = "not"
    TVAL = "tval"
    TDELTA = "tdelta"
    TFRAC = "tfrac"
    SEG = "seg"


#: nodes that hold a value rather than compute one
SOURCES = frozenset({Op.INPUT, Op.CONST, Op.TABLE, Op.DELAY})
#: the comparisons (a Boolean from two numbers)
COMPARE = frozenset({Op.LT, Op.LE, Op.GT, Op.GE, Op.EQ, Op.NE})
#: the Boolean operations (a Boolean from Booleans)
LOGIC = frozenset({Op.AND, Op.OR, Op.NOT})
#: operations whose result is a Boolean
BOOLEAN = COMPARE | LOGIC
#: the look-up table's reads (operands: the index t and the TABLE)
TABLE_READS = frozenset({Op.TVAL, Op.TDELTA, Op.TFRAC, Op.SEG})

#: arity of each op
ARITY: dict[Op, int] = {Op.INPUT: 0, Op.CONST: 0, Op.TABLE: 0, Op.DELAY: 1, Op.ADD: 2,
                        Op.SUB: 2, Op.NEG: 1, Op.MUL: 2, Op.CLAMP: 2, Op.ABS: 1, Op.SIGN: 1,
                        Op.MIN: 2, Op.MAX: 2, Op.SELECT: 3, **{o: 2 for o in COMPARE}, Op.AND: 2,
                        Op.OR: 2, Op.NOT: 1, **{o: 2 for o in TABLE_READS}}


@dataclass(frozen=True)
class IoFormat:
    """Fixed format of an I/O node: a signed integer code of ``bits`` bits.

    ``float_quantize`` marks the output quantization the float reference applies too
    (docs/reference.md, step 9: code = round(f/LSB_f), half up, saturated to the code
    range).
    """

    bits: int
    float_quantize: bool = False


@dataclass(frozen=True)
class Node:
    """One cell of the graph. Operands are referenced by name."""

    name: str
    op: Op
    args: tuple[str, ...] = ()
    value: float | None = None  #: CONST only: the exact real value (axis 0's)
    #: CONST only: the value on each axis of a device (axis_values[0] == value), or None:
    #: the same on every axis
    axis_values: tuple[float, ...] | None = None
    table: tuple[float, ...] | None = None  #: TABLE only: the exact entries (N ≥ 2)
    prime: bool = False  #: DELAY only: first step outputs the source's current value
    group: str = ""  #: a design group, e.g. "velocity", "observer", "const"
    io: IoFormat | None = None  #: fixed I/O format (ADC codes in, DAC codes out)
    doc: str = ""  #: what the node is, citing the paper's equations

    def __post_init__(self) -> None:
        if len(self.args) != ARITY[self.op]:
            raise ValueError(f"node {self.name}: {self.op.value} takes {ARITY[self.op]} operands")
        if (self.op is Op.CONST) != (self.value is not None):
            raise ValueError(f"node {self.name}: only CONST nodes carry a value")
        if (self.op is Op.TABLE) != (self.table is not None):
            raise ValueError(f"node {self.name}: only TABLE nodes carry a table")
        if self.axis_values is not None and (
                self.op is not Op.CONST or len(self.axis_values) < 2
                or self.axis_values[0] != self.value):
            raise ValueError(f"node {self.name}: axis_values are a CONST's values on two or "
                             "more axes, the first its value")

    @property
    def quantizes(self) -> bool:
        """True for the nodes that round and fit their result (the numeric operations and
        the output codes)."""
        return self.op not in SOURCES and self.op not in BOOLEAN


def operand_kinds(op: Op) -> tuple[str, ...]:
    """What each operand of ``op`` must be: "number", "Boolean" or "table"."""
    if op in LOGIC:
        return ("Boolean",) * ARITY[op]
    if op is Op.SELECT:
        return ("Boolean", "number", "number")
    if op in TABLE_READS:
        return ("number", "table")
    if op is Op.DELAY:
        return ("any",)
    return ("number",) * ARITY[op]


class GraphError(ValueError):
    """A malformed controller graph (the message says what and how to fix it)."""


@dataclass(frozen=True)
class Graph:
    """An immutable, validated dataflow graph in evaluation order.

    ``nodes`` is the documented node order: inputs, constants, then operations in an order
    where every operand is computed before it is read (DELAY outputs are available from the
    start of a step, primed ones once their source is computed on the first step).
    """

    nodes: tuple[Node, ...]
    outputs: tuple[str, ...]
    #: (node, physical quantity) pairs: the nodes that estimate an external force, "f_h" (the
    #: operator's, on the master) or "f_e" (the environment's, on the slave). Analyses replace
    #: them by the true force to compare the estimator with ideal force sensing.
    estimates: tuple[tuple[str, str], ...] = ()
    title: str = ""  #: one line naming the controller (file headers of the generated code)
    _index: dict[str, int] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        idx: dict[str, int] = {}
        for i, n in enumerate(self.nodes):
            if n.name in idx:
                raise ValueError(f"duplicate node name {n.name}")
            idx[n.name] = i
        object.__setattr__(self, "_index", idx)
        for n in self.nodes:
            for a in n.args:
                if a not in idx:
                    raise ValueError(f"node {n.name}: unknown operand {a}")
        for o in self.outputs:
            if o not in idx:
                raise ValueError(f"unknown output {o}")
        for e, q in self.estimates:
            if e not in idx:
                raise ValueError(f"unknown estimate node {e}")
            if q not in ("f_h", "f_e"):
                raise ValueError(f"estimate {e}: quantity must be f_h or f_e, not {q}")
        self._check_order()
        self._check_kinds()

    def _check_kinds(self) -> None:
        """Booleans where Booleans are read, numbers where numbers are, tables only by the
        table reads (a :class:`GraphError` naming the node and the fix)."""
        for n in self.nodes:
            wants = operand_kinds(n.op)
            for k, (a, want) in enumerate(zip(n.args, wants, strict=True)):
                src = self[a]
                got = ("table" if src.op is Op.TABLE else "Boolean" if self.is_boolean(a)
                       else "number")
                if want in ("any", got):
                    continue
                what = {"table": "a table", "Boolean": "a Boolean", "number": "a number"}
                fix = {"Boolean": "compare it first (lt, gt, …) or use a Boolean node",
                       "number": "use a number here (select() turns a Boolean into one)",
                       "table": "give the table made by lut()"}[want]
                raise GraphError(f"node {n.name}: operand {k + 1} ({a}) is {what[got]} where "
                                 f"{what[want]} is needed; {fix}")
            if n.op is Op.DELAY and self[n.args[0]].op is Op.TABLE:
                raise GraphError(f"register {n.name} delays the table {n.args[0]}")
            if n.op is Op.SEG:
                xs = self[n.args[1]].table or ()
                if len(xs) < 3 or any(b <= a for a, b in zip(xs, xs[1:], strict=False)):
                    raise GraphError(f"node {n.name}: the breakpoints {n.args[1]} must be 3 or "
                                     "more, strictly increasing (lut(..., breakpoints=…))")
        for o in self.outputs:
            if self.is_boolean(o):
                raise GraphError(f"output {o} is a Boolean; an output code is a number "
                                 "(select() between two values)")

    def _check_order(self) -> None:
        """Every operand must be available when a node is evaluated (see class doc)."""
        ready: set[str] = set()
        for n in self.nodes:
            if n.op is Op.DELAY and not n.prime:
                ready.add(n.name)
        for n in self.nodes:
            if n.op is Op.DELAY and self[n.args[0]].op is Op.DELAY:
                # every engine updates registers at the end of a step from computed values;
                # a chain of registers is written as two delays of computed nodes instead
                raise ValueError(f"register {n.name} reads register {n.args[0]}: chains of "
                                 "registers are not supported")
            if n.op is Op.DELAY:
                if n.prime:
                    if n.args[0] not in ready:
                        raise ValueError(f"primed delay {n.name} precedes its source")
                    ready.add(n.name)
                continue
            for a in n.args:
                if a not in ready:
                    raise ValueError(f"node {n.name} reads {a} before it is computed")
            ready.add(n.name)

    def __getitem__(self, name: str) -> Node:
        return self.nodes[self._index[name]]

    def __iter__(self) -> Iterator[Node]:
        return iter(self.nodes)

    def __len__(self) -> int:
        return len(self.nodes)

    def index(self, name: str) -> int:
        return self._index[name]

    def of(self, *ops: Op) -> tuple[Node, ...]:
        return tuple(n for n in self.nodes if n.op in ops)

    @property
    def inputs(self) -> tuple[Node, ...]:
        return self.of(Op.INPUT)

    @property
    def consts(self) -> tuple[Node, ...]:
        return self.of(Op.CONST)

    @property
    def delays(self) -> tuple[Node, ...]:
        return self.of(Op.DELAY)

    @property
    def tables(self) -> tuple[Node, ...]:
        return self.of(Op.TABLE)

    @property
    def per_axis(self) -> tuple[Node, ...]:
        """The constants whose value differs between the axes (:mod:`.axes`)."""
        return tuple(n for n in self.nodes if n.axis_values is not None)

    def is_decision(self, name: str) -> bool:
        """A discrete decision: a Boolean, or the segment a table on breakpoints chose."""
        return self.is_boolean(name) or self[name].op is Op.SEG

    def is_boolean(self, name: str) -> bool:
        """Whether a node's value is a Boolean (a comparison, AND/OR/NOT, or its register)."""
        n = self[name]
        while n.op is Op.DELAY:
            n = self[n.args[0]]
        return n.op in BOOLEAN

    @property
    def quantized(self) -> tuple[Node, ...]:
        """Nodes that quantize, in graph order: the order of the overflow flag bits."""
        return tuple(n for n in self.nodes if n.quantizes)

    def type_owner(self, name: str) -> str:
        """The node whose type ``name`` carries (a DELAY holds its source's type)."""
        n = self[name]
        while n.op is Op.DELAY:
            n = self[n.args[0]]
        return n.name
