"""The bit-true netlist: a controller graph and its fixed-point design, lowered once.

Every backend reads this and nothing else: the compiled engine's parameter table, the C, HLS
C++, Verilog and VHDL emitters, the HDL schedulers and the DSP48E estimate. No emitter or
template derives a width, a shift or a bound; they spell what a :class:`Cell` says. (The
node-by-node reference evaluator, :mod:`fxp_bilateral.engines.reference`, stays independent
of it on purpose: it recomputes the arithmetic from the graph and the types.)

Values. Every value is a two's complement or unsigned integer word (:class:`Word`): ``raw``
with ``value = raw · 2^−frac``. There are four kinds: the inputs (ADC codes, integers), the
constants (raw integers, quantized once, round-half-even; a per-axis constant has one per
axis of the device, and every bound below holds on every axis), the registers (a previous
period's value of a cell, reset to 0) and the cells (operations, each quantizing its result).

The arithmetic of one cell, exactly as every target computes it:

1. **Operands**: each operand's raw integer (sign-extended when its word is signed,
   zero-extended when unsigned) shifted left by ``Operand.shift``: ADD, SUB and CLAMP align
   both operands to the exact fraction bits ``exact.frac = max(frac_a, frac_b)``; MUL and NEG
   read them unshifted (a product has ``frac_a + frac_b`` fraction bits, a negation ``frac_a``).
2. **Exact result** ``e``: ``a·b``, ``−a``, ``a + b``, ``a − b`` or ``min(max(a, −b), b)``
   (CLAMP; ``b`` is a positive constant). The signed word ``exact`` holds every aligned
   operand and every value ``e`` can take, and has at least ``shift + 1`` bits (so the bit
   below the new LSB exists).
3. **Rounding** by ``shift = exact.frac − out.frac``: ``shift > 0`` drops ``shift`` bits,
   ``r = (e + bias) >> shift`` (arithmetic shift, i.e. floor) with ``bias`` 0 (truncate),
   ``2^(shift−1)`` (half-up) or ``2^(shift−1) − 1 + bit_shift(e)`` (half-even: a tie rounds
   up exactly when the kept part is odd); ``shift < 0`` is an exact left shift; ``0`` keeps
   ``e``. ``round_width`` bits hold ``e`` and ``e + bias`` (or the shifted ``e``); the signed word
   ``rounded`` holds every ``r`` and every value of the out word, so range checks compare two
   values of one signed word.
4. **Fit** to the out word by the overflow mode: ``lo ≤ r ≤ hi`` keeps ``r``; otherwise the
   cell's sticky flag ``flag`` is set and the result is ``hi``/``lo`` (saturate) or the low
   ``out.width`` bits of ``r`` read in the out word's signedness (wrap). ``can_overflow`` is
   False when no operand values can take ``r`` out of range: targets may drop the check (the
   flag bit still exists and stays 0).

Registers take their source cell's value at the end of a period; a ``prime`` register reads
its source's current value on the first period after reset (x[k−1] = x[k], no start-up
kick) — :class:`Prime` marks where in the evaluation order that happens. ``order`` is the
evaluation order: every operand is computed before it is read.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from enum import StrEnum
from fractions import Fraction
from functools import cached_property

from ..fixedpoint.fxtype import FxType, Overflow, Round
from ..model.graph import Op
from .steps import AddBias, CheckRange, Fit, Quantizer, Rounding

#: widest intermediate any target computes (an accepted design is exact on every target)
MAX_INTERMEDIATE_BITS = 128
#: widest intermediate of the compiled int64 engine (and of int64_t C code): one bit of
#: headroom below 64 for the rounding bias and range distances
INT64_BITS = 62


def signed_bits(*values: int) -> int:
    """Fewest two's complement bits holding every one of ``values`` (at least 1)."""
    return max((v if v >= 0 else ~v).bit_length() for v in values) + 1


@dataclass(frozen=True)
class Word:
    """An integer word: ``width`` bits, two's complement when ``signed``, else unsigned;
    value = raw · 2^−frac."""

    width: int
    signed: bool
    frac: int

    @property
    def raw_min(self) -> int:
        return -(1 << (self.width - 1)) if self.signed else 0

    @property
    def raw_max(self) -> int:
        return (1 << (self.width - 1)) - 1 if self.signed else (1 << self.width) - 1

    @property
    def signed_width(self) -> int:
        """Width of the signed word that holds every value (unsigned: one bit more)."""
        return self.width if self.signed else self.width + 1

    @property
    def iwl(self) -> int:
        return self.width - self.frac

    @property
    def fits_int64(self) -> bool:
        """Whether every raw value fits a signed 64-bit integer."""
        return self.width <= 64 if self.signed else self.width <= 63

    def as_signed(self) -> Word:
        """The signed word holding every value (an unsigned word read one bit wider)."""
        return self if self.signed else Word(self.width + 1, True, self.frac)

    def __str__(self) -> str:
        """LabVIEW notation of any width: ``<±25,3>`` / ``<+16,4>``."""
        return f"<{'±' if self.signed else '+'}{self.width},{self.iwl}>"

    @classmethod
    def of(cls, t: FxType) -> Word:
        return cls(t.wl, t.signed, t.frac)


class Kind(StrEnum):
    """What a value of the netlist is."""

    INPUT = "input"
    CONST = "const"
    TABLE = "table"
    REGISTER = "register"
    CELL = "cell"
    LOGIC = "logic"  #: a Boolean cell


#: the word of a Boolean (LabVIEW Boolean): one bit, 0 false, 1 true
BOOL = Word(1, False, 0)


@dataclass(frozen=True)
class Input:
    """An input code, given every period (an ADC code: a signed integer word)."""

    name: str
    word: Word
    doc: str = ""


@dataclass(frozen=True)
class Const:
    """A constant: its raw integer in its word (quantized once, round-half-even)."""

    name: str
    word: Word
    raw: int  #: axis 0's raw integer
    value: float  #: the exact real value it stands for (axis 0's)
    doc: str = ""
    #: a per-axis constant: its raw integer on every axis (a ROM indexed by the axis), else ()
    axis_raws: tuple[int, ...] = ()
    axis_values: tuple[float, ...] = ()  #: and the exact values

    @property
    def quantized(self) -> Fraction:
        return Fraction(self.raw) * Fraction(2) ** (-self.word.frac)

    @property
    def per_axis(self) -> bool:
        return bool(self.axis_raws)

    def raw_at(self, axis: int) -> int:
        """The raw integer on ``axis`` (a constant of every axis: its one raw)."""
        return self.axis_raws[axis] if self.axis_raws else self.raw

    @property
    def raws(self) -> tuple[int, ...]:
        """Every raw integer it takes (one, or one per axis)."""
        return self.axis_raws or (self.raw,)


@dataclass(frozen=True)
class Table:
    """A look-up table's entries (a ROM): raw integers of its word, quantized once like
    constants; read by the table cells at the grid point of their index."""

    name: str
    word: Word
    raws: tuple[int, ...]
    values: tuple[float, ...]  #: the exact entries they stand for
    doc: str = ""

    @property
    def n(self) -> int:
        return len(self.raws)

    @cached_property
    def deltas(self) -> tuple[int, ...]:
        """raws[i + 1] − raws[i], i = 0 … N − 2 (the steps TDELTA reads)."""
        return tuple(self.raws[i + 1] - self.raws[i] for i in range(self.n - 1))


@dataclass(frozen=True)
class TableIndex:
    """How a table cell finds its grid point (netlist/exact.py): its aligned index word has
    ``frac`` fraction bits; ``n`` entries; the index is clamped to 0 … ``lim``."""

    table: str
    n: int
    frac: int

    @property
    def lim(self) -> int:
        return (self.n - 1) << self.frac


@dataclass(frozen=True)
class Register:
    """A state register: its source cell's value of the previous period (same word).

    Reset value ``reset`` (0); with ``prime``, on the first period after reset it reads the
    source's current value (see :class:`Prime`)."""

    name: str
    src: str
    word: Word
    prime: bool = False
    reset: int = 0
    doc: str = ""


@dataclass(frozen=True)
class Operand:
    """One operand of a cell: the value it reads and its alignment shift (module doc, 1)."""

    src: str
    kind: Kind
    word: Word
    shift: int = 0


@dataclass(frozen=True)
class Cell:
    """One operation and its quantization (module doc, steps 1–4)."""

    name: str
    op: Op
    operands: tuple[Operand, ...]
    exact: Word  #: signed word of the exact result (and of the aligned operands)
    exact_lo: int  #: smallest exact result any operand values give (raw at exact.frac)
    exact_hi: int  #: largest exact result
    rnd: Round
    shift: int  #: rounding shift exact.frac − out.frac (negative: exact left shift)
    round_width: int  #: signed bits holding e and e + bias (shift > 0), e << −shift (< 0)
    rounded: Word  #: signed word holding every rounded value and every value of ``out``
    rounded_lo: int  #: smallest rounded value (raw at out.frac)
    rounded_hi: int  #: largest rounded value
    out: Word  #: the node's type
    ovf: Overflow
    flag: int  #: sticky overflow flag bit (the cell's index among the cells)
    can_overflow: bool
    q: Quantizer  #: the quantization as primitive steps (netlist/steps.py)
    index: TableIndex | None = None  #: TVAL, TDELTA, TFRAC: how the index is read
    io: bool = False  #: an output code (DAC)
    group: str = ""
    doc: str = ""

    @property
    def bias(self) -> AddBias | None:
        return self.q.bias

    @property
    def rounding(self) -> Rounding:
        return self.q.rounding

    @property
    def check(self) -> CheckRange | None:
        return self.q.check

    @property
    def fit(self) -> Fit | None:
        return self.q.fit

    @property
    def modes(self) -> str:
        """The rounding and overflow modes in words (comments): ``half-even/saturate``."""
        return f"{self.rnd.value}/{self.ovf.value}"

    def describe(self) -> str:
        """One line for the comments of generated code: the operation, the type, the modes,
        the flag bit."""
        return (f"{self.name} = {self.expr}: {self.out} {self.modes}, flag bit {self.flag}"
                + ("" if self.can_overflow else " (cannot overflow)"))

    def rounding_words(self) -> str:
        """The rounding step in words: ``round off 3 bits half-even``, ``exact <<2``, …"""
        sh = self.shift
        if sh > 0:
            return f"round off {sh} bit{'s' if sh > 1 else ''} {self.rnd.value}"
        return "no rounding" if sh == 0 else f"exact <<{-sh}"

    @property
    def lo(self) -> int:
        return self.out.raw_min

    @property
    def hi(self) -> int:
        return self.out.raw_max

    @property
    def work_bits(self) -> int:
        """Signed bits of the widest integer a software target computes for this cell: the
        aligned operands and exact result, the biased or shifted value, the rounded value
        and its distance to the range (r − lo, for wrapping). C code and the compiled engine
        use 64-bit integers when it is at most :data:`INT64_BITS`."""
        dist = signed_bits(self.rounded_lo - self.lo, self.rounded_hi - self.lo,
                           self.out.raw_max - self.out.raw_min + 1)
        return max(self.exact.width, self.round_width, self.rounded.width, dist)

    @property
    def expr(self) -> str:
        """The operation in words (for comments): ``a * b``, ``clamp(a, ±b)``, …"""
        return expr_words(self.op, [o.src for o in self.operands])


def expr_words(op: Op, args: list[str]) -> str:
    """An operation in words: ``a * b``, ``clamp(a, ±b)``, ``c ? a : b``, …"""
    if op is Op.NEG:
        return f"-{args[0]}"
    if op is Op.NOT:
        return f"!{args[0]}"
    if op is Op.CLAMP:
        return f"clamp({args[0]}, ±{args[1]})"
    if op is Op.SELECT:
        return f"{args[0]} ? {args[1]} : {args[2]}"
    if op in _SYMBOL:
        return f"{args[0]} {_SYMBOL[op]} {args[1]}"
    return f"{op.value}({', '.join(args)})"


_SYMBOL = {Op.ADD: "+", Op.SUB: "-", Op.MUL: "*", Op.LT: "<", Op.LE: "<=", Op.GT: ">",
           Op.GE: ">=", Op.EQ: "==", Op.NE: "!=", Op.AND: "&&", Op.OR: "||"}


@dataclass(frozen=True)
class Logic:
    """A Boolean cell: a comparison of two numbers aligned to the signed word ``exact``
    (netlist/exact.py), or AND, OR, NOT of Booleans (``exact`` None). It does not quantize
    and has no flag."""

    name: str
    op: Op
    operands: tuple[Operand, ...]
    exact: Word | None
    group: str = ""
    doc: str = ""

    @property
    def out(self) -> Word:
        return BOOL

    @property
    def expr(self) -> str:
        return expr_words(self.op, [o.src for o in self.operands])

    @property
    def work_bits(self) -> int:
        return 1 if self.exact is None else self.exact.width

    def describe(self) -> str:
        """One line for the comments of generated code."""
        return f"{self.name} = {self.expr}: Boolean" + (
            f", operands aligned to {self.exact}" if self.exact is not None else "")


@dataclass(frozen=True)
class Prime:
    """The point in the evaluation order where a primed register reads its source on the
    first period after reset."""

    register: str
    src: str


Step = Cell | Logic | Prime
Value = Input | Const | Table | Register | Cell | Logic


@dataclass(frozen=True)
class Netlist:
    """The bit-true netlist of one design (module doc). Read-only; built by
    :func:`.lowering.lower`."""

    design_hash: str
    inputs: tuple[Input, ...]
    consts: tuple[Const, ...]
    registers: tuple[Register, ...]
    order: tuple[Step, ...]  #: evaluation order of the cells (and of the priming reads)
    outputs: tuple[str, ...]  #: the output cells (DAC codes), in port order
    title: str = ""  #: the controller's one-line title (file headers)
    tables: tuple[Table, ...] = ()

    @cached_property
    def cells(self) -> tuple[Cell, ...]:
        """The quantizing cells in evaluation order: cell k has flag bit k."""
        return tuple(s for s in self.order if isinstance(s, Cell))

    @cached_property
    def logic(self) -> tuple[Logic, ...]:
        """The Boolean cells in evaluation order."""
        return tuple(s for s in self.order if isinstance(s, Logic))

    @cached_property
    def computing(self) -> tuple[Cell | Logic, ...]:
        """Every cell, quantizing or Boolean, in evaluation order."""
        return tuple(s for s in self.order if not isinstance(s, Prime))

    @cached_property
    def _index(self) -> dict[str, Value]:
        out: dict[str, Value] = {}
        for group in (self.inputs, self.consts, self.tables, self.registers, self.cells,
                      self.logic):
            for v in group:
                out[v.name] = v
        return out

    def __getitem__(self, name: str) -> Value:
        return self._index[name]

    def table(self, name: str) -> Table:
        t = self._index[name]
        if not isinstance(t, Table):
            raise KeyError(f"{name} is not a table")
        return t

    def cell(self, name: str) -> Cell:
        c = self._index[name]
        if not isinstance(c, Cell):
            raise KeyError(f"{name} is not a cell")
        return c

    def kind(self, name: str) -> Kind:
        return _KIND[type(self._index[name])]

    def word(self, name: str) -> Word:
        """The word a value is read in (a cell: its out word; a Boolean: one bit)."""
        v = self._index[name]
        return v.out if isinstance(v, Cell | Logic) else v.word

    def __iter__(self) -> Iterator[Step]:
        return iter(self.order)

    @property
    def n_flags(self) -> int:
        return len(self.cells)

    @property
    def flag_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.cells)

    @cached_property
    def has_primed(self) -> bool:
        """Whether a register is primed (the targets keep a 'first period' bit only then)."""
        return any(isinstance(s, Prime) for s in self.order)

    @cached_property
    def unread(self) -> frozenset[str]:
        """Inputs, constants, registers and cells whose value nothing reads (no cell, register
        or output): a graph may hold them (such cells still quantize and flag); targets must
        not warn about them."""
        read = {o.src for c in self.computing for o in c.operands}
        read |= {r.src for r in self.registers} | set(self.outputs)
        read |= {s.src for s in self.order if isinstance(s, Prime)}
        names = [v.name for group in (self.inputs, self.consts, self.tables, self.registers,
                                      self.cells, self.logic) for v in group]
        return frozenset(n for n in names if n not in read)

    @cached_property
    def per_axis(self) -> tuple[Const, ...]:
        """The constants that differ between the axes (a ROM indexed by the axis)."""
        return tuple(k for k in self.consts if k.per_axis)

    @cached_property
    def max_work_bits(self) -> int:
        return max((c.work_bits for c in self.computing), default=1)

    @cached_property
    def words_fit_int64(self) -> bool:
        """Whether every node's word (input, constant, table entry, register, cell) fits a
        signed 64-bit integer (its intermediates may not)."""
        return all(self.word(name).fits_int64 for name in self._index)

    @cached_property
    def fits_int64(self) -> bool:
        """Whether every integer of every cell fits the compiled int64 engine."""
        return self.max_work_bits <= INT64_BITS and self.words_fit_int64


_KIND: dict[type, Kind] = {Input: Kind.INPUT, Const: Kind.CONST, Table: Kind.TABLE,
                           Register: Kind.REGISTER, Cell: Kind.CELL, Logic: Kind.LOGIC}
