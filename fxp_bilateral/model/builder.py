"""The public builder of controller graphs: a controller is written node by node with
:class:`GraphBuilder` (the operations of :mod:`.graph`)."""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Sequence

from .graph import ARITY, BOOLEAN, SOURCES, TABLE_READS, Graph, GraphError, IoFormat, Node, Op
from .lut import LutSpec, write_lut

#: a node name: a letter, then letters and digits in groups joined by single underscores (a
#: legal identifier in C, C++, Verilog and VHDL, which forbids "__" and a trailing "_")
NAME_RE = re.compile(r"[A-Za-z][A-Za-z0-9]*(_[A-Za-z0-9]+)*")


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
        #: the look-up tables written so far, by name (``lut(…, table=name)`` reads one)
        self.luts: dict[str, LutSpec] = {}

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

    def const(self, name: str, value: float | Sequence[float], doc: str = "") -> str:
        """A constant: its exact real value, 0 or 2^-100 ≤ |value| ≤ 2^100 (a design quantizes
        it once, to a type of its own: docs/reference.md). Zero is a constant
        too (a select's "else 0", a comparison with 0). A list of values: one per axis of an
        ``[axes] n`` device (n of them, axis 0 first): a per-axis constant, one type
        holding every value (a small ROM indexed by the axis in the HDL)."""
        many = isinstance(value, Sequence) and not isinstance(value, str)
        vals = [_const_value(name, v) for v in (value if many else [value])]  # type: ignore[union-attr]
        if many and len(vals) < 2:
            raise GraphError(f"constant {name}: a list needs one value per axis (2 or more); "
                             "give one number for every axis")
        per = tuple(vals) if many and any(v != vals[0] for v in vals) else None
        return self._add(Node(name, Op.CONST, value=vals[0], axis_values=per, group="const",
                              doc=doc))

    def delay(self, name: str, src: str, prime: bool = False, doc: str = "") -> str:
        """A register: ``src`` of the previous step (0 after reset; ``prime``: the first
        step outputs ``src``'s current value)."""
        return self._add(Node(name, Op.DELAY, (src,), prime=prime, group=self.group, doc=doc))

    def op(self, name: str, op: Op | str, *args: str, doc: str = "",
           io: IoFormat | None = None, group: str | None = None) -> str:
        """An operation node: ``add``, ``sub``, ``mul``, ``min``, ``max`` (two numbers),
        ``neg``, ``abs``, ``sign`` (one), ``clamp`` (a number, a positive constant limit),
        ``select`` (a Boolean, then the two numbers it chooses between), the comparisons ``lt``,
        ``le``, ``gt``, ``ge``, ``eq``, ``ne`` (two numbers: a Boolean), ``and``, ``or`` (two
        Booleans), ``not`` (one)."""
        o = _op(name, op)
        if o in SOURCES:
            raise GraphError(f"node {name}: use input(), const() or delay() for {o.value}")
        if o in TABLE_READS:
            raise GraphError(f"node {name}: {o.value} is a part of lut(); use b.lut()")
        if len(args) != ARITY[o]:
            raise GraphError(f"node {name}: {o.value} takes {ARITY[o]} operands, got "
                             f"{len(args)}")
        g = self.group if group is None else group
        return self._add(Node(name, o, tuple(args), group=g, io=io, doc=doc))

    def lut(self, name: str, x: str, values: Sequence[float] | None = None,
            x_min: float | None = None, x_max: float | None = None, doc: str = "",
            breakpoints: Sequence[float] | None = None, table: str | None = None) -> str:
        """A 1-D look-up table with linear interpolation (LabVIEW's interpolating Look-Up
        Table 1D): ``values`` (N ≥ 2) on the uniform grid x_min, x_min + h, …, x_max,
        h = (x_max − x_min)/(N − 1), or at the N strictly increasing ``breakpoints`` (a
        measured curve: no resampling); between grid points the straight line, outside the
        range the end values.

        Written as nodes of the graph. On the uniform grid: ``<name>_t`` = (x − x_min)/h,
        the grid position (with ``<name>_x0`` = x_min and ``<name>_dx`` = x − x_min unless
        x_min is 0, ``<name>_k`` = 1/h unless it is 1), the table ``<name>_tab`` (its entries
        quantized once, like constants), ``<name>_v`` = value at the grid point below,
        ``<name>_d`` = the step to the next one, ``<name>_f`` = the fraction between them,
        ``<name>_p`` = d·f and ``name`` = v + p. On breakpoints (N ≥ 3; two are the uniform
        grid): the tables ``<name>_xs`` (the breakpoints), ``<name>_tab`` and ``<name>_sl``
        (the slope of each segment), the segment ``<name>_i`` of x, ``<name>_lo``,
        ``<name>_hi`` (the ends), ``<name>_xl`` = max(x, lo), ``<name>_xc`` = min(xl, hi),
        ``<name>_x0`` = the breakpoint, ``<name>_v`` = the value and ``<name>_s`` = the slope
        at segment i, ``<name>_dx`` = xc − x0, ``<name>_p`` = s·dx and ``name`` = v + p. Each
        is typed by the design like any node (``<name>_i`` is an integer 0 … N − 2).

        ``table=`` the name of an earlier ``lut``: another reader of that table (two
        motors reading one friction curve): its tables and constants are shared (one ROM
        per table in every target, one type), only the index and the reads are this one's
        nodes (named as above). Returns ``name``."""
        return write_lut(self, name, x, values, x_min, x_max, doc, breakpoints, table)

    def output(self, name: str, op: Op | str, *args: str, bits: int, doc: str = "") -> str:
        """An output code (DAC), a signed integer of ``bits`` bits: the operation's result
        rounded and fitted by the node's own modes (saturate unless its overflow mode is
        wrap); the float reference rounds half up and saturates."""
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
            if n.op in BOOLEAN:
                raise GraphError(f"output {o} is a Boolean; an output code is a number "
                                 "(select() between two values)")
        for n in self._nodes:
            for a in n.args:
                if a not in by_name:
                    near = difflib.get_close_matches(a, list(by_name), n=1)
                    hint = f"; did you mean {near[0]}?" if near else ""
                    raise GraphError(f"node {n.name}: unknown operand {a}{hint}")
            if n.op is Op.CLAMP and (by_name[n.args[1]].op is not Op.CONST
                                     or not (by_name[n.args[1]].value or 0.0) > 0.0):
                raise GraphError(f"node {n.name}: the limit of a clamp must be a positive "
                                 "constant")
            if n.op is Op.DELAY and by_name[n.args[0]].op is Op.DELAY:
                raise GraphError(f"register {n.name} reads register {n.args[0]}: chains of "
                                 "registers are not supported; delay a computed node instead")
            if n.op is Op.DELAY and by_name[n.args[0]].op in (Op.INPUT, Op.CONST, Op.TABLE):
                raise GraphError(f"register {n.name} delays {n.args[0]}, an input, a "
                                 "constant or a table; delay a computed node")
        head = [n for n in self._nodes if n.op in (Op.INPUT, Op.CONST, Op.TABLE)]
        regs = [n for n in self._nodes if n.op is Op.DELAY and not n.prime]
        rest = _schedule([n for n in self._nodes if n not in head and n not in regs],
                         {n.name for n in head + regs})
        return Graph(tuple(head + regs + rest), outputs, tuple(estimates), title)


def _op(name: str, op: Op | str) -> Op:
    try:
        return Op(op)
    except ValueError:
        valid = ", ".join(o.value for o in Op if o not in SOURCES and o not in TABLE_READS)
        raise GraphError(f"node {name}: unknown op '{op}'; valid ops: {valid} (and lut())"
                         ) from None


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
    loop = " -> ".join(reversed(cyc))
    primed = [n.name for n in todo if n.name in cyc and n.op is Op.DELAY and n.prime]
    if primed:  # on the first step a primed register passes its source through: no register
        return (f"the primed register {primed[0]} closes the loop {loop}: on the first step it "
                f"outputs its source's value of the same step, so the loop has no register "
                f"then; use delay({primed[0]!r}, ..., prime=False) in a loop (0 after reset), "
                "or prime a register outside it")
    return (f"cycle without a register: {loop}; break it with a delay() (a register)")


def _const_value(name: str, value: object) -> float:
    """A constant's value as a float, checked (finite, 0 or within 2^-100..2^100)."""
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise GraphError(f"constant {name}: value {value!r} is not a number") from None
    if not math.isfinite(v):
        raise GraphError(f"constant {name} = {v}: not finite; check the parameters it is "
                         "computed from")
    if v != 0.0 and not 2.0**-100 <= abs(v) <= 2.0**100:
        raise GraphError(f"constant {name} = {v:g}: outside 2^-100..2^100 in magnitude "
                         "(both ends included); rescale the units it is in")
    return v
