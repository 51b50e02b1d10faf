"""The controller's dataflow graph: a small, flat, immutable netlist (SPEC §2).

Every reader — the float engine, the bit-accurate engine, range analysis, the sweep and each
code generator — walks this one graph, so the targets cannot drift apart.

Cells (``Op``) and what they compute, exactly, before the node's own quantization:

========  ===========  ==============================================================
op        operands     exact result
========  ===========  ==============================================================
INPUT     —            an I/O value (ADC code), given per step
CONST     —            ``value`` (a real number; quantized once to the node's type)
DELAY     src          src's value of the previous step (a state register, same type as
                       src, reset to 0; with ``prime`` it outputs src's current value on
                       the first step: x[k−1] = x[k], no start-up kick)
ADD       a, b         a + b
SUB       a, b         a − b
NEG       a            −a
MUL       a, b         a · b
CLAMP     a, lim       min(max(a, −lim), lim)   (lim is a constant > 0)
========  ===========  ==============================================================

Width rules for the bit-accurate engine (fraction bits F, integer value raw·2^−F): ADD/SUB/
CLAMP align operands to F = max(Fa, Fb); MUL gives F = Fa + Fb; NEG keeps F. The exact
result is then rounded to the node's fraction bits and fitted to its word length by the
node's overflow mode. DELAY and INPUT nodes do not quantize (a register holds its source's
type; I/O nodes have a fixed type, ``io_type``).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from enum import StrEnum


class Op(StrEnum):
    INPUT = "input"
    CONST = "const"
    DELAY = "delay"
    ADD = "add"
    SUB = "sub"
    NEG = "neg"
    MUL = "mul"
    CLAMP = "clamp"


#: arity of each op
ARITY: dict[Op, int] = {Op.INPUT: 0, Op.CONST: 0, Op.DELAY: 1, Op.ADD: 2, Op.SUB: 2,
                        Op.NEG: 1, Op.MUL: 2, Op.CLAMP: 2}


@dataclass(frozen=True)
class IoFormat:
    """Fixed format of an I/O node: a signed integer code of ``bits`` bits.

    ``round_half_up`` marks the output quantization the float reference applies too
    (SPEC §2 step 9: code = round(f/LSB_f), half up, saturated to the code range).
    """

    bits: int
    float_quantize: bool = False


@dataclass(frozen=True)
class Node:
    """One cell of the graph. Operands are referenced by name."""

    name: str
    op: Op
    args: tuple[str, ...] = ()
    value: float | None = None  #: CONST only: the exact real value
    prime: bool = False  #: DELAY only: first step outputs the source's current value
    group: str = ""  #: a design group, e.g. "velocity", "observer", "const"
    io: IoFormat | None = None  #: fixed I/O format (ADC codes in, DAC codes out)
    doc: str = ""  #: what the node is, citing SPEC/paper equations

    def __post_init__(self) -> None:
        if len(self.args) != ARITY[self.op]:
            raise ValueError(f"node {self.name}: {self.op.value} takes {ARITY[self.op]} operands")
        if (self.op is Op.CONST) != (self.value is not None):
            raise ValueError(f"node {self.name}: only CONST nodes carry a value")

    @property
    def quantizes(self) -> bool:
        """True for the nodes that round and fit their result (operations and I/O outputs)."""
        return self.op not in (Op.INPUT, Op.CONST, Op.DELAY)


@dataclass(frozen=True)
class Graph:
    """An immutable, validated dataflow graph in evaluation order.

    ``nodes`` is the documented node order: inputs, constants, then operations in an order
    where every operand is computed before it is read (DELAY outputs are available from the
    start of a step, primed ones once their source is computed on the first step).
    """

    nodes: tuple[Node, ...]
    outputs: tuple[str, ...]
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
        self._check_order()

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
    def quantized(self) -> tuple[Node, ...]:
        """Nodes that quantize, in graph order: the order of the overflow flag bits (SPEC §6)."""
        return tuple(n for n in self.nodes if n.quantizes)

    def source_of(self, delay: Node) -> Node:
        return self[delay.args[0]]

    def type_owner(self, name: str) -> str:
        """The node whose type ``name`` carries (a DELAY holds its source's type)."""
        n = self[name]
        while n.op is Op.DELAY:
            n = self[n.args[0]]
        return n.name


class GraphBuilder:
    """Small helper to write a graph in evaluation order."""

    def __init__(self) -> None:
        self._nodes: list[Node] = []
        self.group = ""

    def _add(self, node: Node) -> str:
        self._nodes.append(node)
        return node.name

    def input(self, name: str, bits: int, doc: str = "") -> str:
        return self._add(Node(name, Op.INPUT, group="io", io=IoFormat(bits), doc=doc))

    def const(self, name: str, value: float, doc: str = "") -> str:
        return self._add(Node(name, Op.CONST, value=float(value), group="const", doc=doc))

    def delay(self, name: str, src: str, prime: bool = False, doc: str = "") -> str:
        return self._add(Node(name, Op.DELAY, (src,), prime=prime, group=self.group, doc=doc))

    def op(self, name: str, op: Op, *args: str, doc: str = "", io: IoFormat | None = None,
           group: str | None = None) -> str:
        g = self.group if group is None else group
        return self._add(Node(name, op, tuple(args), group=g, io=io, doc=doc))

    def build(self, outputs: tuple[str, ...]) -> Graph:
        # non-primed delays may refer to nodes defined later (feedback); order the delays
        # by placing all of them right after the constants, primed ones after their source.
        nodes = self._nodes
        head = [n for n in nodes if n.op in (Op.INPUT, Op.CONST)]
        regs = [n for n in nodes if n.op is Op.DELAY and not n.prime]
        rest = [n for n in nodes if n not in head and n not in regs]
        return Graph(tuple(head + regs + rest), outputs)
