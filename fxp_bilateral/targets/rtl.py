"""The HDL statement model: the datapath of a plan as language-neutral statements.

:func:`build` turns an :class:`~.hdl.HdlPlan` into a :class:`Module` — constants, registers,
the combinational body in evaluation order, and the one clocked process — whose statements
name every signal and carry every width and literal (computed here, from the netlist). A
dialect (:mod:`.verilog`, :mod:`.vhdl`) only spells them; neither knows a cell, a rounding
rule or a schedule.

Signals are either *arithmetic* (``signed``: two's complement words the datapath computes
on) or *raw* (bit vectors holding a word of either signedness: ports, registers, fitted
results); a single bit has ``width`` None. Expressions (:data:`Expr`) are the primitive steps
of the netlist's cells, as they read signals.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..model.graph import Op
from ..netlist.netlist import Cell, Logic
from ..netlist.steps import AddBias, Saturate
from .hdl import CellPlan, HdlPlan, Read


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
class Negate:
    a: str


@dataclass(frozen=True)
class AddSub:
    """``a + b`` or ``a − b`` of two signed signals of one width."""

    op: str  #: "+" or "-"
    a: str
    b: str


@dataclass(frozen=True)
class Clamp:
    """``min(max(a, −lim), lim)`` of two signed signals of one width."""

    a: str
    lim: str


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
    """Raw one bit: ``a`` and/or ``b``, or not ``a`` (``b`` None) of one-bit vectors."""

    op: str  #: "and", "or", "not"
    a: str
    b: str | None = None


@dataclass(frozen=True)
class Magnitude:
    """Signed ``width`` bits: |a| (the width holds −min)."""

    a: str
    width: int


@dataclass(frozen=True)
class Extreme:
    """Signed: the smaller (``op`` "<") or the larger (">") of ``a`` and ``b``."""

    op: str
    a: str
    b: str


@dataclass(frozen=True)
class Pick:
    """Signed: ``a`` when the one-bit vector ``cond`` is 1, else ``b``."""

    cond: str
    a: str
    b: str


@dataclass(frozen=True)
class Clip:
    """Signed ``width`` bits: ``a`` clamped to 0 … ``hi``."""

    a: str
    width: int
    hi: int


@dataclass(frozen=True)
class GridPoint:
    """Raw ``to`` bits: min(⌊tc / 2^frac⌋, top) of the non-negative signed ``tc``
    (``width`` bits)."""

    tc: str
    width: int
    frac: int
    top: int
    to: int


@dataclass(frozen=True)
class RomRead:
    """Signed: entry ``index`` of the ROM ``rom`` (index: a raw vector)."""

    rom: str
    index: str


@dataclass(frozen=True)
class FracOf:
    """Signed ``width`` bits: tc − gi · 2^frac (gi: a raw ``gi_width``-bit vector)."""

    tc: str
    gi: str
    gi_width: int
    frac: int
    width: int


Expr = (Extend | AsSigned | Product | Negate | AddSub | Clamp | Biased | Rounded | Compare
        | Or | Low | SatSelect | Choose | PhaseMux | Slice | CompareSigs | Gate | Magnitude
        | Extreme | Pick | Clip | GridPoint | RomRead | FracOf)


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
    """The stage strobes move on: ``ph ← ph << 1 | accept`` over ``stages`` stages."""

    stages: int


@dataclass(frozen=True)
class LoadBit:
    """``dst`` ← bit ``k`` of ``src`` (``done_r ← ph[S]``)."""

    dst: str
    src: str
    k: int


@dataclass(frozen=True)
class SetFlag:
    """``sticky[j]`` ← ``sticky[j]`` or ``ov``."""

    j: int
    ov: str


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


Clocked = Clear | Load | Sequence | LoadBit | SetFlag | SetOne | When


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


# --- building ------------------------------------------------------------------------------------
def _aligned(r: Read, E: int) -> Extend:
    return Extend(r.ident, r.word.width, r.word.signed, E, r.shift)


_VERILOG_CMP = {Op.LT: "<", Op.LE: "<=", Op.GT: ">", Op.GE: ">=", Op.EQ: "==", Op.NE: "!="}


def logic_statements(cp: CellPlan) -> list[Stmt]:
    """A Boolean cell: its aligned operands compared, or a gate of one-bit vectors."""
    c = cp.cell
    assert isinstance(c, Logic)
    n = c.name
    out: list[Stmt] = [Comment(cp.comment())]
    if c.doc:
        out.append(Comment(f"  {c.doc}"))
    out.append(Unused(True, "a Boolean that only a flag or nothing reads"))
    if c.exact is not None:
        E = c.exact.width
        for tag, r in zip(("oa", "ob"), cp.reads, strict=True):
            out.append(Assign(Sig(f"{tag}_{n}", E, True), _aligned(r, E)))
        e: Expr = CompareSigs(_VERILOG_CMP[c.op], f"oa_{n}", f"ob_{n}")
    elif c.op is Op.NOT:
        e = Gate("not", cp.reads[0].ident)
    else:
        e = Gate(c.op.value, cp.reads[0].ident, cp.reads[1].ident)
    out.append(Assign(Sig(cp.q, 1), e, f"{n}: Boolean"))
    out.append(Unused(False))
    return out


def table_statements(cp: CellPlan, c: Cell) -> list[Stmt]:
    """A table read (netlist/exact.py): the aligned index clamped, its grid point, then the
    ROM entry (TVAL, TDELTA) or the fraction (TFRAC), all at the exact width."""
    ix = c.index
    assert ix is not None
    n, E = c.name, c.exact.width
    gw = max(1, (ix.n - 2).bit_length())
    out: list[Stmt] = [Assign(Sig(f"oa_{n}", E, True), _aligned(cp.reads[0], E)),
                       Assign(Sig(f"tc_{n}", E, True), Clip(f"oa_{n}", E, ix.lim),
                              "index clamped to the table"),
                       Assign(Sig(f"gi_{n}", gw), GridPoint(f"tc_{n}", E, ix.frac, ix.n - 2, gw),
                              "grid point below")]
    e: Expr
    if c.op is Op.TFRAC:
        e = FracOf(f"tc_{n}", f"gi_{n}", gw, ix.frac, E)
    else:
        e = RomRead(f"rom_{n}", f"gi_{n}")
    out.append(Assign(Sig(cp.e, E, True), e, f"{n} exact"))
    return out


def table_rom(plan: HdlPlan, c: Cell) -> Rom | None:
    """The ROM of a TVAL (entries) or TDELTA (steps) cell, at its exact width."""
    ix = c.index
    if ix is None or c.op is Op.TFRAC:
        return None
    t = plan.nl.table(ix.table)
    words = t.raws[:-1] if c.op is Op.TVAL else t.deltas
    what = "entries" if c.op is Op.TVAL else "steps"
    return Rom(f"rom_{c.name}", c.exact.width, max(1, (ix.n - 2).bit_length()), words,
               f"{t.name} {what} for {c.name} (LUT ROM, {len(words)} x {c.exact.width} bits)")


def cell_statements(plan: HdlPlan, cp: CellPlan) -> list[Stmt]:
    """One cell: its operands, its operation and its quantization steps."""
    c = cp.cell
    if isinstance(c, Logic):
        return logic_statements(cp)
    n, E = c.name, c.exact.width
    out: list[Stmt] = [Comment(cp.comment())]
    if c.doc:
        out.append(Comment(f"  {c.doc}"))
    out.append(Unused(True, "rounding and fitting drop bits"))
    if c.op is Op.MUL and plan.shared:
        out.append(Comment(f"the product: unit u{plan.sched.unit_of(n)}, registered in {cp.p}"))
    elif c.op is Op.MUL:
        for tag, r in zip(("ma", "mb"), cp.reads, strict=True):
            out.append(Assign(Sig(f"{tag}_{n}", r.word.signed_width, True),
                              AsSigned(r.ident, r.word.width, r.word.signed)))
        out.append(Assign(Sig(cp.e, E, True), Product(f"ma_{n}", f"mb_{n}", E), f"{n} exact"))
    elif c.index is not None:
        out += table_statements(cp, c)
    elif c.op is Op.SELECT:
        for tag, r in zip(("oa", "ob"), cp.reads[1:], strict=True):
            out.append(Assign(Sig(f"{tag}_{n}", E, True), _aligned(r, E)))
        out.append(Assign(Sig(cp.e, E, True), Pick(cp.reads[0].ident, f"oa_{n}", f"ob_{n}"),
                          f"{n} exact"))
    else:
        tags = ("oa", "ob")[:len(cp.reads)]
        for tag, r in zip(tags, cp.reads, strict=True):
            out.append(Assign(Sig(f"{tag}_{n}", E, True), _aligned(r, E)))
        e: Expr
        if c.op is Op.NEG:
            e = Negate(f"oa_{n}")
        elif c.op is Op.ABS:
            e = Magnitude(f"oa_{n}", E)
        elif c.op in (Op.ADD, Op.SUB):
            e = AddSub("+" if c.op is Op.ADD else "-", f"oa_{n}", f"ob_{n}")
        elif c.op in (Op.MIN, Op.MAX):
            e = Extreme("<" if c.op is Op.MIN else ">", f"oa_{n}", f"ob_{n}")
        else:
            e = Clamp(f"oa_{n}", f"ob_{n}")
        out.append(Assign(Sig(cp.e, E, True), e, f"{n} exact"))
    src, sw = cp.exact_src, E
    for st in c.q.steps:
        if isinstance(st, AddBias):
            out.append(Assign(Sig(f"bs_{n}", st.width, True),
                              Biased(src, sw, st.width, st.const, st.odd_bit),
                              "biased for rounding"))
            src, sw = f"bs_{n}", st.width
    R, W = c.rounding.width, c.out.width
    out.append(Assign(Sig(f"r_{n}", R, True), Rounded(src, sw, c.q.shift, R), "rounded"))
    if c.check is not None:
        out.append(Assign(Sig(f"hi_{n}", None), Compare(">", f"r_{n}", R, c.check.hi)))
        out.append(Assign(Sig(f"lo_{n}", None), Compare("<", f"r_{n}", R, c.check.lo)))
        out.append(Assign(Sig(f"ov_{n}", None), Or(f"hi_{n}", f"lo_{n}")))
    q = Sig(cp.q, W)
    if isinstance(c.fit, Saturate):
        out.append(Assign(q, SatSelect(f"hi_{n}", f"lo_{n}", c.fit.hi, c.fit.lo, f"r_{n}", W),
                          f"{n} {c.out}"))
    else:
        out.append(Assign(q, Low(f"r_{n}", W), f"{n} {c.out}" + (", wrap" if c.fit else "")))
    out.append(Unused(False))
    return out


def _units(plan: HdlPlan) -> list[Stmt]:
    """Each shared unit: its port multiplexers (by stage) and its product."""
    out: list[Stmt] = []
    for u in plan.units:
        out += [Blank(), Comment(f"unit {u.name}: {u.a_width} x {u.b_width} signed; narrower "
                                 "operands sign-extended (signed words) or zero-extended "
                                 "(unsigned)")]
        for port, width, side in (("ua", u.a_width, 0), ("ub", u.b_width, 1)):
            arms = tuple((st, Extend(r.ident, r.word.width, r.word.signed, width))
                         for st, r in ((st, (a, b)[side]) for _, st, a, b in u.issues))
            out.append(Assign(Sig(f"{port}_{u.name}", width, True), PhaseMux(arms, width)))
        out.append(Assign(Sig(f"um_{u.name}", u.p_width, True),
                          Product(f"ua_{u.name}", f"ub_{u.name}", u.p_width)))
    return out


def _shared_reads(plan: HdlPlan) -> list[Stmt]:
    """The exact products read out of the units' product registers and the values read out
    of the shared registers."""
    out: list[Stmt] = []
    if plan.units:
        out.append(Unused(True, "rounding drops low bits"))
    for u in plan.units:
        for p, _, _, _ in u.issues:
            pc = plan.by_name[p].cell
            assert isinstance(pc, Cell)
            E = pc.exact.width
            out.append(Assign(Sig(f"p_{p}", E, True), Slice(f"up_{u.name}", u.p_width, E, True)))
    if plan.units:
        out.append(Unused(False))
    for k, vals in enumerate(plan.sched.registers or ()):
        R, W = plan.register_name(k), plan.sched.register_widths[k]
        for v in vals:
            w = plan.by_name[v].cell.out.width
            out.append(Assign(Sig(f"n_{v}", w), Slice(R, W, w, False),
                              f"{v}, stage {plan.by_name[v].stage}"))
    return out


def _body(plan: HdlPlan) -> list[Stmt]:
    out: list[Stmt] = _shared_reads(plan)
    first = plan.primed_first_read_by()
    for cp in plan.cells:
        for pr in first.get(cp.name, []):
            out += [Blank(), Comment(f"{pr.register}: the register, or on the first period "
                                     "after reset its source (no start-up kick)"),
                    Assign(Sig(pr.ident, pr.width), Choose("primed", pr.state, pr.src),
                           f"{pr.register} as read in its stage")]
        out.append(Blank())
        out += cell_statements(plan, cp)
    return out + _units(plan)


def _registers(plan: HdlPlan) -> list[Reg]:
    nl = plan.nl
    out = [Reg(Sig(f"r_{i.name}", i.word.width), f"captured {i.name}") for i in nl.inputs
           if i.name not in nl.unread]
    out += [Reg(Sig(f"s_{r.name}", r.word.width), f"{r.word}: {r.doc}", r.name in nl.unread)
            for r in nl.registers]
    out += [Reg(Sig(f"o_{o}", nl.cell(o).out.width), f"output {o}") for o in nl.outputs]
    if plan.shared:
        for u in plan.units:
            names = ", ".join(f"{p} (stage {st})" for p, st, _, _ in u.issues)
            out.append(Reg(Sig(f"up_{u.name}", u.p_width, True),
                           f"unit {u.name} product (DSP48E M/P register): {names}", True))
        for k, vals in enumerate(plan.sched.registers or ()):
            out.append(Reg(Sig(plan.register_name(k), plan.sched.register_widths[k]),
                           "holds " + ", ".join(vals)))
        return out
    out += [Reg(Sig(cp.p, cp.cell.exact.width, True), f"product of {cp.name} (DSP48E M/P "
                f"register), stage {cp.product_stage}", True)
            for cp in plan.cells if isinstance(cp.cell, Cell) and cp.cell.op is Op.MUL]
    out += [Reg(Sig(cp.n, cp.cell.out.width), f"{cp.name}, stage {cp.stage}")
            for cp in plan.registered_cells]
    return out


def _process(plan: HdlPlan) -> Process:
    """Reset, then per stage the registers its strobe loads."""
    nl, S = plan.nl, plan.S
    reset: list[Clocked] = [Clear("ph", S), Clear("done_r", None)]
    reset += [Clear("primed", None)] * nl.has_primed
    reset += [Clear("sticky", nl.n_flags)]
    reset += [Clear(r, w) for r, w in plan.reset_registers]
    run: list[Clocked] = [Sequence(S), LoadBit("done_r", "ph", S),
                          When("accept", tuple(Load(f"r_{i.name}", i.name) for i in nl.inputs
                                               if i.name not in nl.unread))]
    run += [Load(f"up_{u.name}", f"um_{u.name}", None, "every cycle: the unit's product")
            for u in plan.units]
    for k in range(1, S + 1):
        u = plan.stage_updates(k)
        body: list[Clocked] = [Load(m.dst, m.src, m.bits) for m in u.moves]
        body += [SetFlag(j, ov) for j, ov in u.flags]
        body += [SetOne("primed")] if u.last and nl.has_primed else []
        if body:
            run.append(When("ph", tuple(body), k, f"stage {k}"))
    return Process(tuple(reset), tuple(run))


def build(plan: HdlPlan) -> Module:
    """The statements of the plan's datapath."""
    nl = plan.nl
    consts = tuple(Const(f"K_{k.name}", k.word.width, k.raw, f"{k.word} = {k.raw}·2^"
                         f"{-k.word.frac} ~ {k.value:.9g}: {k.doc}")
                   for k in nl.consts if k.name not in nl.unread)
    roms = tuple(r for cp in plan.cells if isinstance(cp.cell, Cell)
                 for r in [table_rom(plan, cp.cell)] if r is not None)
    return Module(consts, tuple(_registers(plan)), tuple(_body(plan)), _process(plan), roms)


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
        clocked = self.process(self._clocked(m.process.reset), self._clocked(m.process.run))
        return Rendered([self.const(c) for c in m.consts],
                        [ln for r in m.roms for ln in self.rom(r)], regs, signals, body, clocked)
