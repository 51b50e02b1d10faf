"""The cell program: every cell of a netlist lowered once into a closed set of primitive
statements, the one spelling of its arithmetic every back-end renders.

A cell's program computes its exact result from its operands (:class:`Align`, :class:`Add`,
:class:`Sub`, :class:`Neg`, :class:`Mul`, :class:`Compare`, :class:`Gate`,
:class:`Select`, :class:`ShiftDown`, :class:`RomRead`), then quantizes it
(:class:`RoundTo`, :class:`FitTo`); a clamp also reports that it limited its operand
(:class:`Report`, the actuator-saturation count). The composite cells are lowerings into
these, written once in :mod:`.compose` (which the float reference's programs,
:mod:`.ir_float`, build from too):

==========  ==================================================================================
cell        program (after aligning the numbers to the exact word)
==========  ==================================================================================
clamp       gt = a > L, lt = a < −L, e = gt ? L : (lt ? −L : a), report gt or lt
abs         lt = a < 0, e = lt ? −a : a
sign        a in its own signed word: gt = a > 0, lt = a < 0, sp = gt ? 1 : 0, e = lt ? −1 : sp
min / max   c = a < b, e = c ? a : b (min) or c ? b : a (max)
table read  T < 0 → 0, T > (N−1)·2^F → (N−1)·2^F (tc), g = ⌊tc / 2^F⌋, g > N−2 → N−2 (i);
            then the ROM entry i (TVAL, TDELTA) or tc − i·2^F (TFRAC)
segment     c_j = T ≥ X_j (j = 1 … N − 2, the breakpoints as literals), then a balanced tree
            of selects: over j … k, c_m ? (m … k) : (j … m − 1), m the middle, a leaf its
            literal — the largest j with c_j (0 if none) in ⌈log2(N − 1)⌉ selects deep
==========  ==================================================================================

Every value a primitive reads or writes carries its word (:class:`~.netlist.Word`): a
netlist value (:class:`Val`: an input, constant, register, cell or Boolean, read in its own
word), a temporary of the cell (:class:`Tmp`, a signed word wide enough for every value it
takes, from the netlist's range analysis) or a literal (:class:`Lit`). The last primitive of
a program writes the cell's own value. No back-end decides a width, a shift or a bound: it
spells the primitives (a dialect per language with exhaustive dispatch; ``tests/test_ir.py``
checks every primitive × every back-end). A language may fuse what it spells (C inlines the
Booleans, the HDL spells a comparison only selects read inside the select) and leave out
what it has no port for (the HDL, HLS: a clamp's Report).

Temporaries are named ``<tag>_<cell>``; the tags are oa, ob (aligned operands), ma, mb (a
product's), e (the exact result), r (rounded), and the composites' nl, gt, lt, lw, lim, na,
sp, ti, ln, tl, gl, tc, g0, gi, gs, ge<j>, su<j>, sl<j>. The HDL's own wires of a cell (bs,
hi, lo, ov, gx, q, p, k<j>) use other tags.

The C, HLS C++, Verilog and VHDL targets and the bit-accurate engines (the table
interpreter, the graph, design and double-word kernels, through engines/program.py's
instruction table) render these programs; the float reference's engines render the same
lowerings on float64 values (:mod:`.ir_float`).
"""

from __future__ import annotations

import dataclasses
import weakref
from dataclasses import dataclass
from typing import assert_never

from ..fixedpoint.fxtype import Overflow, Round
from ..model.graph import COMPARE, Op
from . import compose
from .netlist import BOOL, Cell, Kind, Logic, Netlist, Word, signed_bits
from .steps import AddBias, CheckRange, Fit, Rounding, ShiftLeft, ShiftRight

#: comparison operators by op (the spelling every language shares)
CMP: dict[Op, str] = {Op.LT: "<", Op.LE: "<=", Op.GT: ">", Op.GE: ">=", Op.EQ: "==",
                      Op.NE: "!="}


@dataclass(frozen=True)
class Val:
    """A netlist value, read in its own word (inputs, constants, registers, cells, Booleans)."""

    name: str
    kind: Kind
    word: Word


@dataclass(frozen=True)
class Tmp:
    """A temporary of a cell's program: ``<tag>_<cell>`` in a signed word (a Boolean: BOOL)."""

    tag: str
    cell: str
    word: Word

    @property
    def name(self) -> str:
        return f"{self.tag}_{self.cell}"


@dataclass(frozen=True)
class Lit:
    """An integer literal in a signed word."""

    value: int
    word: Word


Ref = Val | Tmp | Lit
Dst = Tmp | Val


# --- value primitives -------------------------------------------------------------------------
@dataclass(frozen=True)
class Align:
    """dst = src · 2^shift: the source's raw integer (sign-extended when its word is signed,
    zero-extended when unsigned) shifted left, as dst's signed word (which holds it)."""

    dst: Tmp
    src: Ref
    shift: int


@dataclass(frozen=True)
class Add:
    dst: Tmp
    a: Ref
    b: Ref


@dataclass(frozen=True)
class Sub:
    dst: Tmp
    a: Ref
    b: Ref


@dataclass(frozen=True)
class Neg:
    dst: Tmp
    a: Ref


@dataclass(frozen=True)
class Mul:
    """dst = a · b, exact: dst's word holds every product (it may be narrower than an
    operand's word: a constant narrower than its word; a language may compute modulo
    2^width)."""

    dst: Tmp
    a: Ref
    b: Ref


@dataclass(frozen=True)
class Compare:
    """A Boolean: a ``op`` b (op in < <= > >= == !=) of two values of one signed word."""

    dst: Dst
    op: str
    a: Ref
    b: Ref


@dataclass(frozen=True)
class Gate:
    """A Boolean: a and b, a or b, or not a (``b`` None) of Booleans."""

    dst: Dst
    op: str  #: "and", "or", "not"
    a: Ref
    b: Ref | None = None


@dataclass(frozen=True)
class Select:
    """dst = a when the Boolean ``cond`` is 1, else b (a and b of dst's word)."""

    dst: Tmp
    cond: Ref
    a: Ref
    b: Ref


@dataclass(frozen=True)
class ShiftDown:
    """dst = ⌊a / 2^n⌋ (n ≥ 0) of a non-negative a: the table index's grid point."""

    dst: Tmp
    a: Ref
    n: int


@dataclass(frozen=True)
class RomRead:
    """dst = entry ``index`` of the ROM ``rom`` (:class:`Rom`: raw integers of dst's word)."""

    dst: Tmp
    rom: str
    index: Ref


# --- quantization and reports ---------------------------------------------------------------
@dataclass(frozen=True)
class RoundTo:
    """dst = a rounded to dst's fraction bits by ``rnd`` (a's word: the exact result): the
    netlist's steps (``bias``, ``rounding``; :mod:`.steps`) for the languages that spell them,
    the mode for those that name it (ap_fixed's AP_RND_CONV …)."""

    dst: Tmp
    a: Ref
    rnd: Round
    bias: AddBias | None
    rounding: Rounding

    @property
    def shift(self) -> int:
        """Fraction bits dropped (> 0) or added (< 0)."""
        r = self.rounding
        return r.n if isinstance(r, ShiftRight) else -r.n if isinstance(r, ShiftLeft) else 0


@dataclass(frozen=True)
class FitTo:
    """dst (the cell's value, its out word) = a fitted by ``ovf``: ``check`` None when a
    cannot leave the out word's range (then a's value is the result), else the sticky flag
    ``flag`` is set when it does and the result is saturated or wrapped (``fit``)."""

    dst: Val
    a: Ref
    ovf: Overflow
    check: CheckRange | None
    fit: Fit | None
    flag: int


@dataclass(frozen=True)
class Report:
    """The clamp limited its operand this period (the Boolean ``cond``): the actuator
    saturation the closed loop counts."""

    cond: Ref


Prim = (Align | Add | Sub | Neg | Mul | Compare | Gate | Select | ShiftDown | RomRead
        | RoundTo | FitTo | Report)
#: every primitive, for the tests that loop over them
PRIMS: tuple[type, ...] = (Align, Add, Sub, Neg, Mul, Compare, Gate, Select, ShiftDown,
                           RomRead, RoundTo, FitTo, Report)


@dataclass(frozen=True)
class Rom:
    """A ROM table reads read: a table's entries (without the last) or its steps, raw
    integers in a signed word. Reads of one table's same words at the same word share one
    ROM (two motors reading one friction curve), named after its first reader."""

    name: str
    table: str
    words: tuple[int, ...]
    word: Word
    what: str  #: "entries" or "steps"
    cell: str  #: the first cell that reads it
    readers: tuple[str, ...] = ()  #: every cell that reads it, in evaluation order


@dataclass(frozen=True)
class CellProgram:
    """One cell's primitives, in order; the last writes the cell's value."""

    cell: Cell | Logic
    prims: tuple[Prim, ...]

    @property
    def name(self) -> str:
        return self.cell.name

    @property
    def multiplies(self) -> bool:
        """Whether the program holds a product (a multiplier or a shift-add in hardware)."""
        return any(isinstance(p, Mul) for p in self.prims)


# --- lowering ---------------------------------------------------------------------------------
def _val(nl: Netlist, name: str) -> Val:
    return Val(name, nl.kind(name), nl.word(name))


def _signed(width: int, frac: int) -> Word:
    return Word(width, True, frac)


def program(nl: Netlist, c: Cell | Logic) -> CellProgram:
    """The primitives of cell ``c`` (module doc)."""
    if isinstance(c, Logic):
        return CellProgram(c, tuple(_logic(nl, c)))
    body = _operation(nl, c)
    e = Tmp("e", c.name, c.exact)  # what the operation's primitives write
    r = Tmp("r", c.name, c.rounded)
    q = RoundTo(r, e, c.rnd, c.bias, c.rounding)
    fit = FitTo(Val(c.name, Kind.CELL, c.out), r, c.ovf, c.check, c.fit, c.flag)
    return CellProgram(c, (*body, q, fit))


def _logic(nl: Netlist, c: Logic) -> list[Prim]:
    me = Val(c.name, Kind.LOGIC, BOOL)
    srcs = [_val(nl, o.src) for o in c.operands]
    if c.op in COMPARE:
        assert c.exact is not None
        E = c.exact
        oa, ob = Tmp("oa", c.name, E), Tmp("ob", c.name, E)
        return [Align(oa, srcs[0], c.operands[0].shift), Align(ob, srcs[1], c.operands[1].shift),
                Compare(me, CMP[c.op], oa, ob)]
    if c.op is Op.NOT:
        return [Gate(me, "not", srcs[0])]
    return [Gate(me, c.op.value, srcs[0], srcs[1])]


class _Emit:
    """The composites' primitives (:mod:`.compose`) on integers in words: a new temporary
    ``<tag>_<cell>`` takes the word of the value it is made from (a Boolean: BOOL), a
    literal the word of the value it meets."""

    def __init__(self, cell: str, out: list[Prim]) -> None:
        self.cell, self.out = cell, out

    def _dst(self, dst: str | Ref, word: Word) -> Tmp:
        t = Tmp(dst, self.cell, word) if isinstance(dst, str) else dst
        assert isinstance(t, Tmp)
        return t

    def neg(self, dst: str | Ref, a: Ref) -> Ref:
        t = self._dst(dst, a.word)
        self.out.append(Neg(t, a))
        return t

    def cmp(self, dst: str | Ref, op: str, a: Ref, b: Ref) -> Ref:
        t = self._dst(dst, BOOL)
        self.out.append(Compare(t, op, a, b))
        return t

    def select(self, dst: str | Ref, cond: Ref, a: Ref, b: Ref) -> Ref:
        t = self._dst(dst, a.word)
        self.out.append(Select(t, cond, a, b))
        return t

    def gate(self, dst: str | Ref, op: str, a: Ref, b: Ref) -> Ref:
        t = self._dst(dst, BOOL)
        self.out.append(Gate(t, op, a, b))
        return t

    def lit(self, value: float, like: Ref) -> Ref:
        assert value == int(value)
        return Lit(int(value), like.word)

    def report(self, cond: Ref) -> None:
        self.out.append(Report(cond))


def _operation(nl: Netlist, c: Cell) -> list[Prim]:
    """The exact result's primitives; the last writes ``e_<cell>`` (the exact word)."""
    n, E = c.name, c.exact
    srcs = [_val(nl, o.src) for o in c.operands]
    e = Tmp("e", n, E)

    def aligned(k: int, tag: str) -> tuple[Align, Tmp]:
        t = Tmp(tag, n, E)
        return Align(t, srcs[k], c.operands[k].shift), t

    op, out = c.op, list[Prim]()
    x = _Emit(n, out)
    if op is Op.MUL:  # each operand in its own signed word
        ma, mb = (Tmp(tag, n, s.word.as_signed()) for tag, s in zip(("ma", "mb"), srcs,
                                                                      strict=True))
        return [Align(ma, srcs[0], 0), Align(mb, srcs[1], 0), Mul(e, ma, mb)]
    if op in (Op.ADD, Op.SUB, Op.MIN, Op.MAX, Op.CLAMP):
        (pa, a), (pb, b) = aligned(0, "oa"), aligned(1, "ob")
        out += [pa, pb]
        if op is Op.ADD:
            out.append(Add(e, a, b))
        elif op is Op.SUB:
            out.append(Sub(e, a, b))
        elif op is Op.CLAMP:
            compose.clamp(x, a, b, e)
        else:
            compose.min_max(x, a, b, e, op is Op.MIN)
        return out
    if op is Op.SIGN:  # compared with 0 in the operand's own word: e holds −1, 0, 1
        oa = Tmp("oa", n, srcs[0].word.as_signed())
        out.append(Align(oa, srcs[0], 0))
        compose.sign(x, oa, e)
        return out
    if op in (Op.NEG, Op.ABS):
        pa, a = aligned(0, "oa")
        out.append(pa)
        if op is Op.NEG:
            out.append(Neg(e, a))
        else:
            compose.absolute(x, a, e)
        return out
    if op is Op.SELECT:
        pb, b = aligned(1, "oa")
        pc, cc = aligned(2, "ob")
        return [pb, pc, Select(e, srcs[0], b, cc)]
    if op is Op.SEG:
        return _segment(nl, c, srcs[0], e)
    if op in (Op.TVAL, Op.TDELTA, Op.TFRAC):
        return _table(nl, c, srcs[0], e)
    raise AssertionError(f"no lowering of {op}")  # every cell op is lowered above


def _table(nl: Netlist, c: Cell, src: Val, e: Tmp) -> list[Prim]:
    """The table read's index, grid point and entry or fraction (module doc)."""
    ix = c.index
    assert ix is not None
    n, E = c.name, c.exact
    I = _signed(E.width, ix.frac)  # noqa: E741  (the index word: the exact width)
    G = _signed(signed_bits(ix.n - 1), 0)  # the grid point before its clamp to N − 2
    t = Tmp("ti", n, I)
    out: list[Prim] = [Align(t, src, c.operands[0].shift)]

    def grid(tc: Ref) -> Ref:  # ⌊tc / 2^F⌋
        g0 = Tmp("g0", n, G)
        out.append(ShiftDown(g0, tc, ix.frac))
        return g0

    tc, gi = compose.table_index(_Emit(n, out), t, ix.lim, ix.n - 2, grid)
    if c.op is Op.TFRAC:
        gs = Tmp("gs", n, I)
        return [*out, Align(gs, gi, ix.frac), Sub(e, tc, gs)]
    rom = rom_of(nl, c)
    assert rom is not None
    return [*out, RomRead(e, rom.name, gi)]


def _segment(nl: Netlist, c: Cell, src: Val, e: Tmp) -> list[Prim]:
    """The segment of the index among the breakpoints (module doc)."""
    ix = c.index
    assert ix is not None and ix.n >= 3
    n, E = c.name, c.exact
    C = _signed(E.width, ix.frac)  # the comparison word: the exact width at seg_frac
    t = Tmp("ti", n, C)
    xs = [r << c.operands[1].shift for r in nl.table(ix.table).raws]
    out: list[Prim] = [Align(t, src, c.operands[0].shift)]
    compose.segment(_Emit(n, out), t, xs, e)
    return out


def rom_of(nl: Netlist, c: Cell) -> Rom | None:
    """The ROM a TVAL (the entries but the last) or TDELTA (the steps) cell reads, at its
    exact word (shared with the other readers of the same words: :class:`Rom`); None for
    any other cell."""
    return _shared_roms(nl)[0].get(c.name)


def _own_rom(nl: Netlist, c: Cell) -> Rom | None:
    ix = c.index
    if ix is None or c.op not in (Op.TVAL, Op.TDELTA):
        return None
    t = nl.table(ix.table)
    if c.op is Op.TVAL:
        return Rom(f"rom_{c.name}", t.name, t.raws[:-1], c.exact, "entries", c.name)
    return Rom(f"rom_{c.name}", t.name, t.deltas, c.exact, "steps", c.name)


_roms: dict[int, tuple[weakref.ref[Netlist], tuple[dict[str, Rom], tuple[Rom, ...]]]] = {}


def _shared_roms(nl: Netlist) -> tuple[dict[str, Rom], tuple[Rom, ...]]:
    """Per reading cell its ROM, and every ROM once (first reader's order): the reads of one
    table's same words at one word share the ROM of the first (computed once per
    netlist object)."""
    key = id(nl)
    hit = _roms.get(key)
    if hit is not None and hit[0]() is nl:
        return hit[1]
    first: dict[tuple[object, ...], Rom] = {}
    readers: dict[str, list[str]] = {}
    of: dict[str, str] = {}
    for c in nl.cells:
        r = _own_rom(nl, c)
        if r is None:
            continue
        k = (r.table, r.what, r.word, r.words)
        shared = first.setdefault(k, r)
        readers.setdefault(shared.name, []).append(c.name)
        of[c.name] = shared.name
    every = {r.name: dataclasses.replace(r, readers=tuple(readers[r.name]))
             for r in first.values()}
    out = ({cell: every[name] for cell, name in of.items()}, tuple(every.values()))
    _roms[key] = (weakref.ref(nl, lambda _r: _roms.pop(key, None)), out)
    return out


_lowered: dict[int, tuple[weakref.ref[Netlist], tuple[CellProgram, ...]]] = {}


def programs(nl: Netlist) -> tuple[CellProgram, ...]:
    """Every cell's program, in evaluation order (lowered once per netlist object)."""
    key = id(nl)
    hit = _lowered.get(key)
    if hit is not None and hit[0]() is nl:
        return hit[1]
    progs = tuple(program(nl, c) for c in nl.computing)
    _lowered[key] = (weakref.ref(nl, lambda _r: _lowered.pop(key, None)), progs)
    return progs


def products(nl: Netlist) -> tuple[Cell, ...]:
    """The cells whose program holds a product, in evaluation order."""
    out = []
    for p in programs(nl):
        if p.multiplies:
            assert isinstance(p.cell, Cell)
            out.append(p.cell)
    return tuple(out)


def roms(nl: Netlist) -> tuple[Rom, ...]:
    """Every ROM the netlist's table reads read, once (shared by its readers), in the order
    of their first readers."""
    return _shared_roms(nl)[1]


def reads(p: Prim) -> tuple[Ref, ...]:
    """The values a primitive reads."""
    match p:
        case Align(src=s):
            return (s,)
        case Add(a=a, b=b) | Sub(a=a, b=b) | Mul(a=a, b=b) | Compare(a=a, b=b):
            return (a, b)
        case Neg(a=a) | ShiftDown(a=a) | RoundTo(a=a) | FitTo(a=a):
            return (a,)
        case Gate(a=a, b=b):
            return (a,) if b is None else (a, b)
        case Select(cond=c, a=a, b=b):
            return (c, a, b)
        case RomRead(index=i):
            return (i,)
        case Report(cond=c):
            return (c,)
        case _:
            assert_never(p)


def writes(p: Prim) -> Dst | None:
    """The value a primitive writes (None: a Report writes nothing)."""
    return None if isinstance(p, Report) else p.dst
