"""The bit-true netlist: a controller graph and its fixed-point design, lowered once.

Every backend reads this and nothing else: the compiled engine's parameter table, the C, HLS
C++, Verilog and VHDL emitters, the HDL schedulers and the DSP48E estimate. No emitter or
template derives a width, a shift or a bound; they spell what a :class:`Cell` says. (The
node-by-node reference evaluator, :mod:`fxp_bilateral.engines.reference`, stays independent
of it on purpose: it recomputes the arithmetic from the graph and the types.)

Values. Every value is a two's complement or unsigned integer word (:class:`Word`): ``raw``
with ``value = raw · 2^−frac``. There are four kinds: the inputs (ADC codes, integers), the
constants (raw integers, quantized once, round-half-even), the registers (a previous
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

import weakref
from collections.abc import Iterator
from dataclasses import dataclass
from enum import StrEnum
from fractions import Fraction
from functools import cached_property

from ..errors import UserError
from ..fixedpoint.design import Design
from ..fixedpoint.fxtype import FxType, Overflow, Round
from ..model.graph import Op
from .steps import AddBias, CheckRange, Fit, Quantizer, Rounding, bias_bound, quantizer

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
    REGISTER = "register"
    CELL = "cell"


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
    raw: int
    value: float  #: the exact real value it stands for
    doc: str = ""

    @property
    def quantized(self) -> Fraction:
        return Fraction(self.raw) * Fraction(2) ** (-self.word.frac)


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
        a = self.operands[0].src
        if self.op is Op.NEG:
            return f"-{a}"
        b = self.operands[1].src
        if self.op is Op.CLAMP:
            return f"clamp({a}, ±{b})"
        return f"{a} {_SYMBOL[self.op]} {b}"


_SYMBOL = {Op.ADD: "+", Op.SUB: "-", Op.MUL: "*"}


@dataclass(frozen=True)
class Prime:
    """The point in the evaluation order where a primed register reads its source on the
    first period after reset."""

    register: str
    src: str


Step = Cell | Prime


@dataclass(frozen=True)
class Netlist:
    """The bit-true netlist of one design (module doc). Read-only; build with :func:`lower`."""

    design_hash: str
    inputs: tuple[Input, ...]
    consts: tuple[Const, ...]
    registers: tuple[Register, ...]
    order: tuple[Step, ...]  #: evaluation order of the cells (and of the priming reads)
    outputs: tuple[str, ...]  #: the output cells (DAC codes), in port order
    title: str = ""  #: the controller's one-line title (file headers)

    @cached_property
    def cells(self) -> tuple[Cell, ...]:
        """The cells in evaluation order: cell k has flag bit k."""
        return tuple(s for s in self.order if isinstance(s, Cell))

    @cached_property
    def _index(self) -> dict[str, Input | Const | Register | Cell]:
        out: dict[str, Input | Const | Register | Cell] = {}
        for group in (self.inputs, self.consts, self.registers, self.cells):
            for v in group:
                out[v.name] = v
        return out

    def __getitem__(self, name: str) -> Input | Const | Register | Cell:
        return self._index[name]

    def cell(self, name: str) -> Cell:
        c = self._index[name]
        if not isinstance(c, Cell):
            raise KeyError(f"{name} is not a cell")
        return c

    def kind(self, name: str) -> Kind:
        v = self._index[name]
        return (Kind.INPUT if isinstance(v, Input) else Kind.CONST if isinstance(v, Const)
                else Kind.REGISTER if isinstance(v, Register) else Kind.CELL)

    def word(self, name: str) -> Word:
        """The word a value is read in (a cell: its out word)."""
        v = self._index[name]
        return v.out if isinstance(v, Cell) else v.word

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
        read = {o.src for c in self.cells for o in c.operands}
        read |= {r.src for r in self.registers} | set(self.outputs)
        read |= {s.src for s in self.order if isinstance(s, Prime)}
        names = [v.name for group in (self.inputs, self.consts, self.registers, self.cells)
                 for v in group]
        return frozenset(n for n in names if n not in read)

    @cached_property
    def max_work_bits(self) -> int:
        return max((c.work_bits for c in self.cells), default=1)

    @cached_property
    def fits_int64(self) -> bool:
        """Whether every integer of every cell fits the compiled int64 engine."""
        words = [self.word(name) for name in self._index]
        return self.max_work_bits <= INT64_BITS and all(w.fits_int64 for w in words)


# ------------------------------------------------------------------------------------------
# lowering: graph + design → netlist
# ------------------------------------------------------------------------------------------

def _exact_range(op: Op, A: tuple[int, int], B: tuple[int, int]
                 ) -> tuple[int, int, tuple[int, ...]]:
    """Extremes of the exact result over operand ranges A, B (aligned), and of everything
    the cell holds (aligned operands, result)."""
    if op is Op.NEG:
        return -A[1], -A[0], (A[0], A[1], -A[1], -A[0])
    if op is Op.MUL:
        prods = [x * y for x in A for y in B]
        return min(prods), max(prods), (*A, *B, min(prods), max(prods))
    if op is Op.ADD:
        return A[0] + B[0], A[1] + B[1], (*A, *B, A[0] + B[0], A[1] + B[1])
    if op is Op.SUB:
        return A[0] - B[1], A[1] - B[0], (*A, *B, A[0] - B[1], A[1] - B[0])
    # CLAMP: min(max(a, −lim), lim) with lim > 0 lies in [max(a_lo, −lim), min(a_hi, lim)];
    # the exact word holds a, ±lim as well
    held = (*A, *B, -B[0], -B[1])
    lo = min(max(A[0], -B[1]), B[1])
    hi = max(min(A[1], B[1]), -B[1])
    return lo, hi, held


def _round_range(lo: int, hi: int, sh: int) -> tuple[int, int]:
    """Rounding is monotone and moves a value by less than one output LSB: the rounded
    extremes lie within floor(lo/2^sh) .. ceil(hi/2^sh)."""
    if sh > 0:
        return lo >> sh, -((-hi) >> sh)
    return lo << -sh, hi << -sh


_lowered: dict[int, tuple[weakref.ref[Design], Netlist]] = {}


def lower(design: Design) -> Netlist:
    """The netlist of a :class:`~fxp_bilateral.fixedpoint.design.Design` (lowered once per
    design object); a UserError when an exact intermediate would need more than
    :data:`MAX_INTERMEDIATE_BITS` bits."""
    key = id(design)
    hit = _lowered.get(key)
    if hit is not None and hit[0]() is design:
        return hit[1]
    nl = _lower(design)
    _lowered[key] = (weakref.ref(design, lambda _r: _lowered.pop(key, None)), nl)
    return nl


def _lower(d: Design) -> Netlist:
    g = d.graph
    words: dict[str, Word] = {}
    bounds: dict[str, tuple[int, int]] = {}  # raw values a value can take
    inputs = []
    for n in g.inputs:
        w = Word.of(d.fx(n.name))
        words[n.name] = w
        bounds[n.name] = (w.raw_min, w.raw_max)
        inputs.append(Input(n.name, w, n.doc))
    consts = []
    for n in g.consts:
        assert n.value is not None
        w = Word.of(d.fx(n.name))
        raw = d.const_raw[n.name]
        words[n.name] = w
        bounds[n.name] = (raw, raw)
        consts.append(Const(n.name, w, raw, n.value, n.doc))
    for n in g:
        if n.op is Op.DELAY or n.quantizes:
            w = Word.of(d.fx(n.name))
            words[n.name] = w
            bounds[n.name] = (w.raw_min, w.raw_max)
    registers = tuple(Register(n.name, g.type_owner(n.name), words[n.name], n.prime, 0, n.doc)
                      for n in g.delays)
    kinds = {n.name: (Kind.INPUT if n.op is Op.INPUT else Kind.CONST if n.op is Op.CONST
                      else Kind.REGISTER if n.op is Op.DELAY else Kind.CELL) for n in g}
    order: list[Step] = []
    flag = 0
    for n in g:
        if n.op is Op.DELAY and n.prime:
            order.append(Prime(n.name, n.args[0]))
            continue
        if not n.quantizes:
            continue
        t = d.type_of(n.name)
        out = Word.of(t.fx)
        ws = [words[a] for a in n.args]
        if n.op is Op.MUL:
            F = ws[0].frac + ws[1].frac
        elif n.op is Op.NEG:
            F = ws[0].frac
        else:
            F = max(w.frac for w in ws)
        shifts = [F - w.frac if n.op in (Op.ADD, Op.SUB, Op.CLAMP) else 0 for w in ws]
        ops = tuple(Operand(a, kinds[a], words[a], s) for a, s in zip(n.args, shifts,
                                                                      strict=True))
        A = tuple(v << shifts[0] for v in bounds[n.args[0]])
        B = tuple(v << shifts[1] for v in bounds[n.args[1]]) if len(n.args) > 1 else (0, 0)
        elo, ehi, held = _exact_range(n.op, A, B)  # type: ignore[arg-type]
        sh = F - out.frac
        ex_w = max(signed_bits(*held), sh + 1)
        if sh > 0:
            round_w = max(ex_w, signed_bits(elo, ehi + bias_bound(sh, t.rnd)))
        elif sh < 0:
            round_w = signed_bits(elo << -sh, ehi << -sh)
        else:
            round_w = signed_bits(elo, ehi)
        rlo, rhi = _round_range(elo, ehi, sh)
        rd_w = signed_bits(rlo, rhi, out.raw_min, out.raw_max)
        can = rlo < out.raw_min or rhi > out.raw_max
        q = quantizer(sh, t.rnd, t.ovf, round_w, rd_w, out.raw_min, out.raw_max, out.width,
                      can, flag)
        cell = Cell(n.name, n.op, ops, Word(ex_w, True, F), elo, ehi, t.rnd, sh, round_w,
                    Word(rd_w, True, out.frac), rlo, rhi, out, t.ovf, flag, can, q,
                    io=n.io is not None, group=n.group, doc=n.doc)
        if cell.work_bits > MAX_INTERMEDIATE_BITS:
            raise UserError(
                f"node {n.name} needs a {cell.work_bits}-bit exact intermediate (> "
                f"{MAX_INTERMEDIATE_BITS}); narrow its operands' types or align their "
                "fraction bits in [types]")
        order.append(cell)
        flag += 1
    return Netlist(d.hash, tuple(inputs), tuple(consts), registers, tuple(order),
                   tuple(g.outputs), g.title)
