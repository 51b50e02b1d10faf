"""The HDL statement model: the datapath as language-neutral statements.

:func:`.rtl_build.build` turns an :class:`~.hdl.HdlPlan` into a :class:`Module` — constants,
ROMs, registers, the combinational body in evaluation order, and the one clocked process —
whose statements name every signal and carry every width and literal (computed from the
netlist). A :class:`Dialect` (:mod:`.verilog`, :mod:`.vhdl`) only spells them; neither knows
a cell, a rounding rule or a schedule.

Signals are either *arithmetic* (``signed``: two's complement words the datapath computes
on) or *raw* (bit vectors holding a word of either signedness: ports, registers, fitted
results); a single bit has ``width`` None. Expressions (:data:`Expr`) are the primitive steps
of the netlist's cells, as they read signals.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Sig:
    """A signal: ``width`` bits (None: a single bit), arithmetic (``signed``) or raw."""

    name: str
    width: int | None
    signed: bool = False


# --- expressions -------------------------------------------------------------------------------
@dataclass(frozen=True)
class Extend:
    """Raw vector ``src`` (a word of ``word_signed`` signedness) sign- or zero-extended and
    shifted left by ``shift``: a signed ``to``-bit value (an operand aligned to the exact
    word)."""

    src: str
    width: int
    word_signed: bool
    to: int
    shift: int = 0


@dataclass(frozen=True)
class AsSigned:
    """Raw vector ``src`` read as a signed value of its signed width (unsigned: one bit
    more)."""

    src: str
    width: int
    word_signed: bool


@dataclass(frozen=True)
class Product:
    """``a · b`` of two signed signals, as ``to`` bits (the exact product fits)."""

    a: str
    b: str
    to: int


@dataclass(frozen=True)
class Literal:
    """A signed ``width``-bit constant."""

    value: int
    width: int


@dataclass(frozen=True)
class Negate:
    a: str


@dataclass(frozen=True)
class AddSub:
    """``a + b`` or ``a − b`` of two signed signals of one width."""

    op: str  #: "+" or "-"
    a: str
    b: str


@dataclass(frozen=True)
class Biased:
    """Signed ``src`` (``width`` bits) as ``to`` bits plus ``const`` (plus bit ``odd_bit`` of
    src)."""

    src: str
    width: int
    to: int
    const: int
    odd_bit: int | None


@dataclass(frozen=True)
class Rounded:
    """Signed ``src`` (``width`` bits) shifted right (floor) by ``n`` > 0, left by −n < 0,
    or kept (0): a signed ``to``-bit value (the rounded word)."""

    src: str
    width: int
    n: int
    to: int


@dataclass(frozen=True)
class Compare:
    """One bit: signed ``a`` (``width`` bits) ``>`` or ``<`` the literal ``value``."""

    op: str
    a: str
    width: int
    value: int


@dataclass(frozen=True)
class Or:
    """One bit: ``a`` or ``b``."""

    a: str
    b: str


@dataclass(frozen=True)
class Low:
    """Raw: the low ``to`` bits of the signed ``src``."""

    src: str
    to: int


@dataclass(frozen=True)
class SatSelect:
    """Raw ``to`` bits: ``hi_value`` when bit ``hi``, ``lo_value`` when bit ``lo``, else the
    low bits of the signed ``src``."""

    hi: str
    lo: str
    hi_value: int
    lo_value: int
    src: str
    to: int


@dataclass(frozen=True)
class Choose:
    """Raw ``width`` bits: ``a`` when bit ``cond`` is 1, else ``b``."""

    cond: str
    a: str
    b: str


@dataclass(frozen=True)
class PhaseMux:
    """Signed ``width`` bits: the arm of the stage strobe that is high (the last arm when
    none is): a shared unit's port multiplexer."""

    arms: tuple[tuple[int, AsSigned | Extend], ...]
    width: int


@dataclass(frozen=True)
class Slice:
    """The low ``to`` bits of ``src`` (signed if ``signed``), or ``src`` sign-extended to
    ``to`` bits when it is narrower (``width`` < ``to``)."""

    src: str
    width: int
    to: int
    signed: bool


@dataclass(frozen=True)
class CompareSigs:
    """Raw one bit: signed ``a`` ``op`` signed ``b`` (op: <, <=, >, >=, ==, !=)."""

    op: str
    a: str
    b: str


@dataclass(frozen=True)
class Gate:
    """Raw one bit: ``a`` and/or/xor ``b``, or not ``a`` (``b`` None) of one-bit vectors."""

    op: str  #: "and", "or", "xor", "not"
    a: str
    b: str | None = None


@dataclass(frozen=True)
class Pick:
    """Signed: ``a`` when the one-bit vector ``cond`` is 1, else ``b``."""

    cond: str
    a: str
    b: str


@dataclass(frozen=True)
class PickIf:
    """Signed: ``a`` when signed ``x`` ``op`` signed ``y`` (one width), else ``b``: a select
    on a comparison nothing else reads."""

    op: str
    x: str
    y: str
    a: str
    b: str


@dataclass(frozen=True)
class RomRead:
    """Signed: entry ``index`` of the ROM ``rom`` (index: a raw vector)."""

    rom: str
    index: str


@dataclass(frozen=True)
class MemRead:
    """Word ``index`` (an unsigned raw vector) of the per-axis memory ``mem``: read
    combinationally (a LUT RAM's asynchronous read), or 0 while the one-bit ``valid`` is low
    (an axis that has not run since reset: the memories have no reset)."""

    mem: str
    index: str
    width: int
    valid: str | None = None


@dataclass(frozen=True)
class IsAxis:
    """One bit: the unsigned ``width``-bit raw vector ``index`` equals ``value`` (``below``:
    is less than it)."""

    index: str
    width: int
    value: int
    below: bool = False


@dataclass(frozen=True)
class AxisPick:
    """``arms[index]`` of raw vectors of one width (the last arm for any larger index;
    ``zero`` > 0: that many zero bits for any index beyond the arms instead)."""

    index: str
    width: int
    arms: tuple[str, ...]
    zero: int = 0


@dataclass(frozen=True)
class Cat:
    """The one-bit ``hi`` above the ``width``-bit raw vector ``lo`` (one bit wider)."""

    hi: str
    lo: str
    width: int


@dataclass(frozen=True)
class BitAt:
    """Bit ``index`` (an unsigned raw vector) of the raw vector ``src``."""

    src: str
    index: str


Expr = (Extend | AsSigned | Product | Literal | Negate | AddSub | Biased | Rounded | Compare
        | Or | Low | SatSelect | Choose | PhaseMux | Slice | CompareSigs | Gate | Pick | PickIf
        | RomRead | MemRead | BitAt | IsAxis | AxisPick | Cat)


# --- statements -------------------------------------------------------------------------------
@dataclass(frozen=True)
class Comment:
    text: str


@dataclass(frozen=True)
class Blank:
    pass


@dataclass(frozen=True)
class Assign:
    """A combinational signal and its expression (declared and assigned)."""

    sig: Sig
    expr: Expr
    comment: str = ""


@dataclass(frozen=True)
class Unused:
    """The signals declared until ``Unused(False)`` may have bits nothing reads (a lint
    waiver where the dialect has one)."""

    begin: bool
    why: str = ""


Stmt = Comment | Blank | Assign | Unused


@dataclass(frozen=True)
class Const:
    name: str
    width: int
    raw: int
    comment: str


@dataclass(frozen=True)
class Rom:
    """A read-only table of signed ``width``-bit words, addressed by an ``index_width``-bit
    unsigned index (a LUT ROM: read combinationally)."""

    name: str
    width: int
    index_width: int
    words: tuple[int, ...]
    comment: str


@dataclass(frozen=True)
class Mem:
    """A per-axis memory: ``depth`` raw words of ``width`` bits, indexed by axis (no reset:
    a LUT RAM where the tool infers one)."""

    name: str
    width: int
    depth: int
    comment: str


@dataclass(frozen=True)
class Reg:
    """A register (reset and power-up value 0)."""

    sig: Sig
    comment: str
    unused: bool = False  #: nothing reads it, or not all of its bits


# --- the clocked process ------------------------------------------------------------------------
@dataclass(frozen=True)
class Clear:
    """Reset: ``dst`` ← 0."""

    dst: str
    width: int | None


@dataclass(frozen=True)
class Load:
    """``dst`` ← ``src`` (into its low ``bits`` only when set)."""

    dst: str
    src: str
    bits: int | None = None
    comment: str = ""


@dataclass(frozen=True)
class Sequence:
    """The stage strobes move on: ``ph ← ph << 1 | src`` over ``stages`` stages (``src``:
    ``accept``, or ``tok`` on a datapath of several axes, where a new axis enters every II
    cycles)."""

    stages: int
    src: str = "accept"


@dataclass(frozen=True)
class Store:
    """``mem[index]`` ← ``src`` (a per-axis memory's write port)."""

    mem: str
    index: str
    src: str


@dataclass(frozen=True)
class SetBitAt:
    """Bit ``index`` of the raw vector ``dst`` ← 1."""

    dst: str
    index: str


@dataclass(frozen=True)
class LoadBit:
    """``dst`` ← bit ``k`` of ``src`` (``done_r ← ph[S]``)."""

    dst: str
    src: str
    k: int


@dataclass(frozen=True)
class SetFlag:
    """``sticky[j]`` ← ``sticky[j]`` or ``ov`` (``vec``: another flags register)."""

    j: int
    ov: str
    vec: str = "sticky"


@dataclass(frozen=True)
class SetOne:
    dst: str


@dataclass(frozen=True)
class When:
    """``body`` when the one-bit ``cond`` is high (``strobe``: stage strobe ``ph[k]``)."""

    cond: str
    body: tuple[Clocked, ...]
    strobe: int | None = None
    comment: str = ""


Clocked = Clear | Load | Sequence | LoadBit | SetFlag | SetOne | When | Store | SetBitAt


@dataclass(frozen=True)
class Process:
    reset: tuple[Clocked, ...]
    run: tuple[Clocked, ...]


@dataclass(frozen=True)
class Module:
    """The datapath's statements (module doc)."""

    consts: tuple[Const, ...]
    registers: tuple[Reg, ...]
    body: tuple[Stmt, ...]
    process: Process
    roms: tuple[Rom, ...] = ()
    mems: tuple[Mem, ...] = ()


# --- spelling ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Rendered:
    """A module's sections as lines of one language (the template places them)."""

    consts: list[str]
    roms: list[str]  #: the ROMs' declarations (VHDL: types and constants; Verilog: functions)
    registers: list[str]
    signals: list[str]  #: declarations of the combinational signals (VHDL; Verilog: none)
    body: list[str]
    clocked: list[str]


class Dialect:
    """How one language spells the statements; subclasses define the spelling methods."""

    comment: str = "//"
    indent: str = "    "

    # what a dialect spells
    def expr(self, e: Expr) -> str:
        raise NotImplementedError

    def assign(self, a: Assign) -> tuple[str | None, str]:
        """(declaration or None, statement) of a combinational signal."""
        raise NotImplementedError

    def unused(self, u: Unused) -> str | None:
        return None

    def reg(self, r: Reg) -> list[str]:
        raise NotImplementedError

    def const(self, c: Const) -> str:
        raise NotImplementedError

    def rom(self, r: Rom) -> list[str]:
        raise NotImplementedError

    def clear(self, c: Clear) -> str:
        raise NotImplementedError

    def load(self, x: Load) -> str:
        raise NotImplementedError

    def sequence(self, x: Sequence) -> str:
        raise NotImplementedError

    def load_bit(self, x: LoadBit) -> str:
        raise NotImplementedError

    def set_flag(self, x: SetFlag) -> str:
        raise NotImplementedError

    def set_one(self, x: SetOne) -> str:
        raise NotImplementedError

    def when(self, x: When) -> tuple[str, str]:
        """(opening, closing) line of a conditional block."""
        raise NotImplementedError

    def mem(self, m: Mem) -> list[str]:
        raise NotImplementedError

    def store(self, x: Store) -> str:
        raise NotImplementedError

    def set_bit_at(self, x: SetBitAt) -> str:
        raise NotImplementedError

    def process(self, reset: list[str], run: list[str]) -> list[str]:
        raise NotImplementedError

    # the walk, shared
    def _clocked(self, items: tuple[Clocked, ...]) -> list[str]:
        out: list[str] = []
        for x in items:
            if isinstance(x, When):
                head, tail = self.when(x)
                out += [head, *(self.indent + ln for ln in self._clocked(x.body)), tail]
            elif isinstance(x, Clear):
                out.append(self.clear(x))
            elif isinstance(x, Load):
                out.append(self.load(x))
            elif isinstance(x, Sequence):
                out.append(self.sequence(x))
            elif isinstance(x, LoadBit):
                out.append(self.load_bit(x))
            elif isinstance(x, SetFlag):
                out.append(self.set_flag(x))
            elif isinstance(x, Store):
                out.append(self.store(x))
            elif isinstance(x, SetBitAt):
                out.append(self.set_bit_at(x))
            else:
                out.append(self.set_one(x))
        return out

    def render(self, m: Module) -> Rendered:
        signals: list[str] = []
        body: list[str] = []
        for st in m.body:
            if isinstance(st, Comment):
                body.append(f"{self.comment} {st.text}")
            elif isinstance(st, Blank):
                body.append("")
            elif isinstance(st, Unused):
                line = self.unused(st)
                if line is not None:
                    body.append(line)
            else:
                decl, line = self.assign(st)
                if decl is not None:
                    signals.append(decl)
                body.append(line)
        regs = [ln for r in m.registers for ln in self.reg(r)]
        regs += [ln for mem in m.mems for ln in self.mem(mem)]
        clocked = self.process(self._clocked(m.process.reset), self._clocked(m.process.run))
        return Rendered([self.const(c) for c in m.consts],
                        [ln for r in m.roms for ln in self.rom(r)], regs, signals, body, clocked)
