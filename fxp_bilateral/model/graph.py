"""The controller's dataflow graph: a small, flat, immutable netlist.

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

import math
import re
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
    value: float | None = None  #: CONST only: the exact real value
    prime: bool = False  #: DELAY only: first step outputs the source's current value
    group: str = ""  #: a design group, e.g. "velocity", "observer", "const"
    io: IoFormat | None = None  #: fixed I/O format (ADC codes in, DAC codes out)
    doc: str = ""  #: what the node is, citing the paper's equations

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
        """Nodes that quantize, in graph order: the order of the overflow flag bits."""
        return tuple(n for n in self.nodes if n.quantizes)

    def source_of(self, delay: Node) -> Node:
        return self[delay.args[0]]

    def type_owner(self, name: str) -> str:
        """The node whose type ``name`` carries (a DELAY holds its source's type)."""
        n = self[name]
        while n.op is Op.DELAY:
            n = self[n.args[0]]
        return n.name


#: a node name: a letter, then letters and digits in groups joined by single underscores (a
#: legal identifier in C, C++, Verilog and VHDL, which forbids "__" and a trailing "_")
NAME_RE = re.compile(r"[A-Za-z][A-Za-z0-9]*(_[A-Za-z0-9]+)*")


class GraphError(ValueError):
    """A malformed controller graph (the message says what and how to fix it)."""


class GraphBuilder:
    """Write a controller graph node by node (the public way to describe a controller).

    Names are checked as they are added; :meth:`build` orders the operations so that every
    operand is computed before it is read (the order written is kept where it allows) and
    refuses a cycle that has no register in it. ``group`` (an attribute) is the design group
    the following nodes join (the ``[types.groups]`` rules of a fixed-point design).
    """

    def __init__(self) -> None:
        self._nodes: list[Node] = []
        self._names: set[str] = set()
        self.group = ""

    def _add(self, node: Node) -> str:
        if not NAME_RE.fullmatch(node.name):
            raise GraphError(f"node name '{node.name}' is not an identifier (a letter, then "
                             "letters, digits and single underscores, not at the end)")
        if node.name.lower() in self._names:
            raise GraphError(f"node {node.name} is defined twice (names that differ only in "
                             "case count as one: VHDL ignores case)")
        self._names.add(node.name.lower())
        self._nodes.append(node)
        return node.name

    def input(self, name: str, bits: int, doc: str = "") -> str:
        """An input code (ADC), a signed integer of ``bits`` bits."""
        _check_bits(name, bits)
        return self._add(Node(name, Op.INPUT, group="io", io=IoFormat(bits), doc=doc))

    def const(self, name: str, value: float, doc: str = "") -> str:
        """A constant: its exact real value (a design quantizes it once)."""
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise GraphError(f"constant {name}: value {value!r} is not a number") from None
        if not math.isfinite(v):
            raise GraphError(f"constant {name} = {v}: not finite; check the parameters it is "
                             "computed from")
        if v == 0.0:
            raise GraphError(f"constant {name} = 0: a zero constant has no fixed-point type "
                             "of its own; remove it and the terms it multiplies")
        if not 2.0**-100 < abs(v) < 2.0**100:
            raise GraphError(f"constant {name} = {v:g}: outside 2^-100..2^100 in magnitude; "
                             "rescale the units it is in")
        return self._add(Node(name, Op.CONST, value=v, group="const", doc=doc))

    def delay(self, name: str, src: str, prime: bool = False, doc: str = "") -> str:
        """A register: ``src`` of the previous step (0 after reset; ``prime``: the first
        step outputs ``src``'s current value)."""
        return self._add(Node(name, Op.DELAY, (src,), prime=prime, group=self.group, doc=doc))

    def op(self, name: str, op: Op | str, *args: str, doc: str = "",
           io: IoFormat | None = None, group: str | None = None) -> str:
        """An operation node (``add``, ``sub``, ``neg``, ``mul``, ``clamp``)."""
        o = _op(name, op)
        if o in (Op.INPUT, Op.CONST, Op.DELAY):
            raise GraphError(f"node {name}: use input(), const() or delay() for {o.value}")
        if len(args) != ARITY[o]:
            raise GraphError(f"node {name}: {o.value} takes {ARITY[o]} operands, got "
                             f"{len(args)}")
        g = self.group if group is None else group
        return self._add(Node(name, o, tuple(args), group=g, io=io, doc=doc))

    def output(self, name: str, op: Op | str, *args: str, bits: int, doc: str = "") -> str:
        """An output code (DAC): the operation's result rounded to a signed integer of
        ``bits`` bits and saturated to its range (the float reference rounds half up)."""
        _check_bits(name, bits)
        return self.op(name, op, *args, doc=doc, io=IoFormat(bits, float_quantize=True),
                       group="io")

    def build(self, outputs: tuple[str, ...] | list[str],
              estimates: tuple[tuple[str, str], ...] = (), title: str = "") -> Graph:
        """The validated :class:`Graph`: inputs, constants, registers, then the operations in
        an order where each operand is ready (:class:`GraphError` when it cannot be)."""
        outputs = tuple(outputs)
        if not outputs:
            raise GraphError("the graph has no outputs; pass the output codes to build()")
        by_name = {n.name: n for n in self._nodes}
        for o in outputs:
            n = by_name.get(o)
            if n is None:
                raise GraphError(f"output {o} is not a node of the graph")
            if n.io is None or n.op is Op.INPUT:
                raise GraphError(f"output {o} is not an output code; define it with output()")
        for n in self._nodes:
            for a in n.args:
                if a not in by_name:
                    raise GraphError(f"node {n.name}: unknown operand {a}")
            if n.op is Op.CLAMP and (by_name[n.args[1]].op is not Op.CONST
                                     or not (by_name[n.args[1]].value or 0.0) > 0.0):
                raise GraphError(f"node {n.name}: the limit of a clamp must be a positive "
                                 "constant")
            if n.op is Op.DELAY and by_name[n.args[0]].op is Op.DELAY:
                raise GraphError(f"register {n.name} reads register {n.args[0]}: chains of "
                                 "registers are not supported; delay a computed node instead")
            if n.op is Op.DELAY and by_name[n.args[0]].op in (Op.INPUT, Op.CONST):
                raise GraphError(f"register {n.name} delays {n.args[0]}, an input or a "
                                 "constant; delay a computed node")
        head = [n for n in self._nodes if n.op in (Op.INPUT, Op.CONST)]
        regs = [n for n in self._nodes if n.op is Op.DELAY and not n.prime]
        rest = _schedule([n for n in self._nodes if n not in head and n not in regs],
                         {n.name for n in head + regs})
        return Graph(tuple(head + regs + rest), outputs, tuple(estimates), title)


def _op(name: str, op: Op | str) -> Op:
    try:
        return Op(op)
    except ValueError:
        valid = ", ".join(o.value for o in Op if o not in (Op.INPUT, Op.CONST, Op.DELAY))
        raise GraphError(f"node {name}: unknown op '{op}'; valid ops: {valid}") from None


def _check_bits(name: str, bits: int) -> None:
    if not isinstance(bits, int) or isinstance(bits, bool) or not 2 <= bits <= 32:
        raise GraphError(f"node {name}: an I/O code has 2 to 32 bits, not {bits!r}")


def _schedule(nodes: list[Node], ready: set[str]) -> list[Node]:
    """Stable topological order: repeatedly the first node (in written order) whose operands
    are ready; a node left over sits on a cycle with no register, reported as one."""
    ready = set(ready)
    todo = list(nodes)
    out: list[Node] = []
    while todo:
        for k, n in enumerate(todo):
            if all(a in ready for a in n.args):
                out.append(n)
                ready.add(n.name)
                del todo[k]
                break
        else:
            raise GraphError(_cycle_message(todo, ready))
    return out


def _cycle_message(todo: list[Node], ready: set[str]) -> str:
    deps = {n.name: [a for a in n.args if a not in ready] for n in todo}
    start = todo[0].name
    path = [start]
    seen = {start: 0}
    cur = start
    while True:
        nxt = deps[cur][0]
        if nxt in seen:
            cyc = path[seen[nxt]:] + [nxt]
            break
        seen[nxt] = len(path)
        path.append(nxt)
        cur = nxt
    return (f"cycle without a register: {' -> '.join(reversed(cyc))}; break it with a "
            "delay() (a register)")
