"""What the Verilog and VHDL targets share: the plan of the fully parallel datapath.

The plan reads the netlist and its stage schedule (:mod:`fxp_bilateral.netlist.schedule`)
and names every signal; the two language modules only spell it. Interface (both languages):

========  =====  ==================================================================
port      dir    meaning
========  =====  ==================================================================
clk       in     the clock (the loop's clock; nothing is generated inside)
reset     in     synchronous, active high: clears the state registers, the sticky
                 flags, the output codes and the sequencer (the state after power-up)
enable    in     clock enable (LabVIEW's enable chain): while low nothing changes
start     in     one-cycle strobe: the input codes are valid; ignored while busy
<inputs>  in     the input codes (ADC), two's complement
done      out    high for one enabled cycle L cycles after start: outputs are valid
<outputs> out    the output codes (DAC), held from done to the next done
flags     out    sticky overflow flags, bit j = cell j (split in ≤ 64-bit ports)
========  =====  ==================================================================

Signal names: ``r_<input>`` captured inputs, ``K_<const>`` constants, ``s_<register>``
state registers, and per cell ``<name>``: ``oa_``/``ob_`` aligned operands, ``e_`` exact
result, ``p_`` registered product, ``bs_`` biased value, ``r_`` rounded value, ``ov_``
overflow, ``q_`` fitted result, ``n_`` its register; a product computed as a shift-add
(``[hardware] const_mult``) adds ``t<j>_`` shifted terms and ``sa<l>_<j>_`` partial sums.
``v_<register>_<k>`` is a primed register's value read in stage k (its source on the first
period after reset).
"""

from __future__ import annotations

import dataclasses
import re
import textwrap
import unicodedata
from dataclasses import dataclass
from enum import StrEnum
from typing import ClassVar

from ..config import MAX_AXES
from ..errors import UserError
from ..netlist.csd import ShiftAdd
from ..netlist.dsp import shift_adds
from ..netlist.ir import CellProgram, Tmp, products, programs, roms
from ..netlist.ir import Rom as IrRom
from ..netlist.ir import reads as ir_reads
from ..netlist.ir import writes as ir_writes
from ..netlist.netlist import Cell, Kind, Logic, Netlist, Register, Word
from ..netlist.schedule import schedule
from ..netlist.share import shared_schedule
from ..netlist.timing import MAX_LEVELS, Schedule
from .base import Target, TargetOptions, Testbench, header_lines, vector_columns

#: widest port LabVIEW FPGA's IP Integration Node takes (fixed-point terminals ≤ 64 bits)
MAX_PORT_BITS = 64
#: ports of the interface with fixed names
CONTROL_PORTS = ("clk", "reset", "enable", "start", "done", "flags")
#: the further ports of a datapath of several axes (an I/O node of that name is refused there)
AXES_PORTS = ("in_we", "in_axis", "out_axis")
#: the sequencer's signals of a datapath of several axes (``[axes] n`` > 1)
AXES_SIGNALS = ("issuing", "ia", "gap", "pm", "gap_zero", "cnt", "adv", "adv_last", "tok",
                "ia_now", "ia_inc", "gap_dec", "II_GAP", "ONE", "done_n", "y_flags",
                "LAST_AXIS", "ob", "ob_w", "shown", "ow_addr", "or_addr")

_VHDL_IDENT = re.compile(r"[A-Za-z](_?[A-Za-z0-9])*")
#: words reserved in VHDL-2008 or Verilog-2005 (a port may not be named after one)
RESERVED = frozenset("""
abs access after alias all and architecture array assert assume attribute begin block body
buffer bus case component configuration constant context cover default disconnect downto
else elsif end entity exit fairness file for force function generate generic group guarded
if impure in inertial inout is label library linkage literal loop map mod nand new next nor
not null of on open or others out package parameter port postponed procedure process
property protected pure range record register reject release rem report restrict return
rol ror select sequence severity shared signal sla sll sra srl strong subtype then to
transport type unaffected units until use variable vmode vprop vunit wait when while with
xnor xor always assign automatic bufif0 bufif1 casex casez cell cmos config deassign defparam
design disable edge endcase endconfig endfunction endgenerate endmodule endprimitive
endspecify endtable endtask event forever fork genvar highz0 highz1 ifnone incdir include
initial input instance integer join large liblist localparam macromodule medium module
negedge nmos noshowcancelled notif0 notif1 output pmos posedge primitive pull0 pull1 pulldown
pullup pulsestyle_ondetect pulsestyle_onevent rcmos real realtime reg repeat rnmos rpmos
rtran rtranif0 rtranif1 scalared showcancelled signed small specify specparam strong0 strong1
supply0 supply1 table task time tran tranif0 tranif1 tri tri0 tri1 triand trior trireg
unsigned uwire vectored wand weak0 weak1 wire wor
""".split())


class Src(StrEnum):
    """How a cell reads an operand in its stage."""

    INPUT = "input"  #: a captured input code r_<name>
    CONST = "const"  #: a constant K_<name>
    STATE = "state"  #: a state register s_<name>
    PRIMED = "primed"  #: a primed register's value wire v_<name>_<k>
    COMB = "comb"  #: a cell of the same stage: its fitted result q_<name>
    REG = "reg"  #: a cell of an earlier stage: its register n_<name>


@dataclass(frozen=True)
class Read:
    """An operand as a cell reads it: the raw vector ``ident`` of word ``word``, aligned by
    ``shift`` (ADD/SUB/CLAMP) into the cell's exact word."""

    ident: str
    word: Word
    shift: int
    how: Src


@dataclass(frozen=True)
class PrimedRead:
    """``v_<register>_<stage>``: the register, or its source's value on the first period."""

    ident: str
    register: str
    state: str  #: the state register's vector
    src: str  #: the source's vector as read in that stage
    width: int


@dataclass(frozen=True)
class CellPlan:
    """Everything a language module needs to spell one cell."""

    cell: Cell | Logic
    stage: int
    product_stage: int | None
    reads: tuple[Read, ...]
    registered: bool  #: whether n_<name> exists (read in a later stage or at the period end)
    e: str  #: exact result (wire)
    p: str  #: registered product (a cell that multiplies)
    q: str  #: fitted result (wire)
    n: str  #: its register
    multiplies: bool = False  #: its program holds a product (netlist/ir.py)

    @property
    def name(self) -> str:
        return self.cell.name

    @property
    def exact_src(self) -> str:
        """The vector the rounding step reads: the product register for a product."""
        return self.p if self.multiplies else self.e

    def comment(self) -> str:
        c = self.cell
        where = f"stage {self.stage}" + (f", product registered in stage {self.product_stage}"
                                         if self.product_stage is not None else "")
        if isinstance(c, Logic):
            return f"{c.describe()}; {where}"
        return (c.describe().replace(", flag bit ", ", flag ") + f"; {where}; exact {c.exact}, "
                + c.rounding_words())


@dataclass(frozen=True)
class Move:
    """A register load: ``dst`` ← ``src``, into its low ``bits`` only (a shared register
    wider than the value) or whole (``bits`` None)."""

    dst: str
    src: str
    bits: int | None = None


@dataclass(frozen=True)
class StageUpdates:
    """The registers the end of stage ``k`` loads (``moves``) and the sticky flags it sets
    (``flags``: bit ← overflow wire); ``last``: also primed ← 1."""

    k: int
    moves: list[Move]
    flags: list[tuple[int, str]]
    last: bool


@dataclass(frozen=True)
class UnitPlan:
    """A shared multiplier unit: port widths and, per product bound to it, the stage it
    issues in and the operands (already in A/B order) it reads then."""

    index: int
    a_width: int
    b_width: int
    issues: tuple[tuple[str, int, Read, Read], ...]  #: (product cell, stage, port A, port B)

    @property
    def p_width(self) -> int:
        return self.a_width + self.b_width

    @property
    def name(self) -> str:
        return f"u{self.index}"


@dataclass(frozen=True)
class Port:
    name: str
    out: bool
    width: int | None  #: None: a single std_logic / wire
    doc: str
    labview: str  #: the LabVIEW terminal type it maps to


@dataclass(frozen=True)
class FlagPort:
    name: str
    lo: int  #: lowest flag bit it carries
    width: int


#: the HDL's own wires of a cell, ``<prefix>_<cell>``
HDL_WIRES = ("oa", "ob", "oc", "ma", "mb", "e", "p", "bs", "r", "hi", "lo", "ov", "q", "n", "tc",
             "gi", "gx", "rom")


class HdlPlan:
    """The datapath of a netlist, fully parallel or resource-shared (``opts.dsp`` units):
    stages, names, reads, units, registers, ports (module doc). Built once, read-only."""

    def __init__(self, nl: Netlist, opts: TargetOptions, max_levels: int = MAX_LEVELS
                 ) -> None:
        self.nl = nl
        self.opts = opts
        #: the products computed as shift-adds (``[hardware] const_mult``)
        self.shift_adds: dict[str, ShiftAdd] = shift_adds(nl, opts.const_mult)
        sa = frozenset(self.shift_adds)
        self.sched = (shared_schedule(nl, opts.dsp, max_levels, opts.period_cycles, sa)
                      if opts.dsp > 0 else schedule(nl, max_levels, sa))
        self.S = self.sched.stages
        _check_names(nl)
        registered = _registered(nl, self.sched)
        self._multiplies = {c.name for c in products(nl)}
        self.cells = tuple(self._plan(c, c.name in registered) for c in nl.computing)
        self.by_name = {cp.name: cp for cp in self.cells}
        self.primed = _primed_reads(nl, self.sched, self.cells)
        self._programs = {p.name: p for p in programs(nl)}
        self._roms = {r.name: r for r in roms(nl)}
        self.units = self._units()
        if self.shared:
            for cp in self.cells:  # the scheduler's lifetimes and the reads planned here agree
                assert cp.registered == (self.sched.register_of(cp.name) is not None), cp.name
        #: master-slave axis pairs time-multiplexed through this datapath (``[axes] n``)
        self.axes = opts.axes
        #: bits of an axis index
        self.aw = max(1, (self.axes - 1).bit_length())
        self.ii = axis_interval(self) if self.axes > 1 else self.latency
        if self.axes_latency > opts.period_cycles:
            P, L, ii = opts.period_cycles, self.latency, self.ii
            most = min(MAX_AXES, (P - L) // ii + 1) if P >= L else 0
            arch = f"{opts.dsp}-unit" if self.shared else "parallel"
            hint = ""
            if self.shared:
                par = HdlPlan(nl, dataclasses.replace(opts, dsp=0, axes=1), max_levels)
                if par.latency + (self.axes - 1) * axis_interval(par) <= P:
                    hint = ", or the parallel datapath (--dsp 0) serves all of them"
            raise UserError(
                f"[axes] n = {self.axes}: the {arch} datapath needs L + (n-1)*II = {L} + "
                f"{self.axes - 1}*{ii} = {self.axes_latency} cycles, more than the {P}-cycle "
                f"control period; at most {most} axes fit{hint}")
        self._check_identifiers()

    # --- several axes: the axis schedule ----------------------------------------------------
    def state_reads(self, reg: str) -> list[int]:
        """The stages that read state register ``reg`` (as itself or as a primed value)."""
        out = []
        for cp in self.cells:
            at = cp.product_stage if cp.product_stage is not None else cp.stage
            for o, r in zip(cp.cell.operands, cp.reads, strict=True):
                if o.src == reg and r.how in (Src.STATE, Src.PRIMED):
                    out.append(at)
        return out

    def state_load_stage(self, reg: Register) -> int | None:
        """Several axes: the stage whose end loads the working register ``s_<reg>`` from the
        axis's state memory (0: as the axis enters) — just before its first read, and no
        later than its source's stage (the memory takes the new value there); None: never
        read."""
        reads = self.state_reads(reg.name)
        if not reads:
            return None
        return max(0, min(min(reads) - 1, self.sched.stage_of(reg.src)))

    def input_reads(self, name: str) -> list[int]:
        return [cp.product_stage if cp.product_stage is not None else cp.stage
                for cp in self.cells for o in cp.cell.operands if o.src == name]

    def dead_values(self) -> set[str]:
        """Several axes: the registered cells whose register nothing reads any more (their
        value went to the state memory in its own stage): their register is not written."""
        occ_reads = {r.ident for cp in self.cells for r in cp.reads}
        occ_reads |= {p.src for p in self.primed}
        occ_reads |= {f"n_{o}" for o in self.nl.outputs}
        return {cp.name for cp in self.cells if cp.registered and cp.n not in occ_reads}

    def occupancy(self) -> dict[str, list[tuple[int, int]]]:
        """Per register of the datapath, the (write stage, last read stage) of every value it
        holds for one axis (the axis schedule's lifetimes; stage 0: as the axis enters)."""
        nl, S = self.nl, self.S
        reads: dict[str, list[int]] = {}

        def rd(ident: str, k: int) -> None:
            reads.setdefault(ident, []).append(k)
        for cp in self.cells:
            at = cp.product_stage if cp.product_stage is not None else cp.stage
            for r in cp.reads:
                pr = self.primed_read(r.ident) if r.how is Src.PRIMED else None
                if pr is not None:
                    rd(pr.src, at)
                elif r.how is not Src.PRIMED:
                    rd(r.ident, at)
            if cp.product_stage is not None:
                rd(cp.exact_src, cp.stage)
        for o in nl.outputs:  # into the output memory at the last stage
            if self.sched.stage_of(o) < S:
                rd(f"n_{o}", S)
        out: dict[str, list[tuple[int, int]]] = {}
        for i in nl.inputs:
            rs = self.input_reads(i.name)
            if rs:
                out[f"r_{i.name}"] = [(0, max(rs))]
        for reg in nl.registers:
            k0 = self.state_load_stage(reg)
            if k0 is not None:
                out[f"s_{reg.name}"] = [(k0, max(self.state_reads(reg.name)))]
        for cp in self.cells:
            if cp.product_stage is not None and (not self.shared or cp.name in self.shift_adds):
                out[cp.p] = [(cp.product_stage, cp.stage)]
            if not cp.registered or f"n_{cp.name}" not in reads:
                continue  # several axes: a value read by nothing is not written (dead_values)
            last = max(reads[f"n_{cp.name}"])
            held = self.value_register(cp.name)
            key = cp.n if held is None else held[0]
            out.setdefault(key, []).append((cp.stage, last))

        for u in self.units:  # the product register: the stage after each issue
            out[f"up_{u.name}"] = [(st, st + 1) for _, st, _, _ in u.issues]
        assert all(0 <= w <= e <= S for v in out.values() for w, e in v)
        return out


    @property
    def shared(self) -> bool:
        """The resource-shared datapath (``[hardware] dsp = N``), not the parallel one."""
        return self.sched.shared

    def _units(self) -> tuple[UnitPlan, ...]:
        out = []
        for u in self.sched.units or ():
            issues = []
            for name in u.products:
                cp = self.by_name[name]
                a, b = cp.reads
                if name in u.swapped:
                    a, b = b, a
                stage = cp.product_stage
                assert stage is not None
                issues.append((name, stage, a, b))
            out.append(UnitPlan(u.index, u.a_width, u.b_width, tuple(issues)))
        return tuple(out)

    def register_name(self, k: int) -> str:
        return f"R{k}"

    def value_register(self, name: str) -> tuple[str, int] | None:
        """(shared register, its width) holding a cell's value (shared datapath only)."""
        k = self.sched.register_of(name)
        return None if k is None else (self.register_name(k), self.sched.register_widths[k])

    def _check_identifiers(self) -> None:
        """Every emitted identifier is distinct, ignoring case (VHDL): prefixes + node names."""
        nl = self.nl
        names = ["ph", "done_r", "primed", "sticky", "busy", "accept",
                 *(p.name for p in self.ports())]
        if self.axes > 1:
            names += [*AXES_SIGNALS, *(f"ax_{k}" for k in range(1, self.S + 1)),
                      *(f"pv_{k}" for k in range(self.S + 1))]
            names += [f"{pre}_{i.name}" for i in nl.inputs for pre in ("im", "mi")]
            names += [f"{pre}_{r.name}" for r in nl.registers for pre in ("sm", "ms")]
            names += [f"{pre}_{o}" for o in nl.outputs for pre in ("om", "y")]
            names += [f"sticky_{a}" for a in range(self.axes)]
            names += [f"at_{k}_{a}" for k in range(1, self.S + 1) for a in range(self.axes)]
        names += [f"r_{i.name}" for i in nl.inputs] + [f"K_{k.name}" for k in nl.consts]
        names += [f"s_{r.name}" for r in nl.registers] + [f"o_{o}" for o in nl.outputs]
        names += [p.ident for p in self.primed]
        names += [self.register_name(k) for k in range(len(self.sched.registers or ()))]
        for u in self.units:
            names += [f"{pre}_{u.name}" for pre in ("ua", "ub", "um", "up")]
        own = {c.name: {f"{pre}_{c.name}" for pre in HDL_WIRES} for c in nl.computing}
        for prog in programs(nl):  # and the cell programs' temporaries (netlist/ir.py's tags)
            temps = {r.name for q in prog.prims for r in (*ir_reads(q), ir_writes(q))
                     if isinstance(r, Tmp)}
            names += sorted(own[prog.name] | temps)
        seen: dict[str, str] = {}
        for n in names:
            if n.lower() in seen:
                raise UserError(f"HDL targets: the signal names '{seen[n.lower()]}' and '{n}' "
                                "collide (VHDL ignores case); rename the node")
            seen[n.lower()] = n

    # --- reads -------------------------------------------------------------------------------
    def value(self, name: str, stage: int) -> str:
        """The vector holding value ``name`` as read in ``stage``."""
        return _value(self.nl, self.sched, name, stage)[0]

    def _plan(self, c: Cell | Logic, registered: bool) -> CellPlan:
        slot = self.sched.slots[c.name]
        read_stage = slot.product_stage if slot.product_stage is not None else slot.stage
        reads = []
        for o in c.operands:
            ident, how = _value(self.nl, self.sched, o.src, read_stage)
            reads.append(Read(ident, o.word, o.shift, how))
        return CellPlan(c, slot.stage, slot.product_stage, tuple(reads), registered,
                        f"e_{c.name}", f"p_{c.name}", f"q_{c.name}", f"n_{c.name}",
                        c.name in self._multiplies)

    def program(self, name: str) -> CellProgram:
        """The cell program of cell ``name`` (netlist/ir.py)."""
        return self._programs[name]

    def rom(self, name: str) -> IrRom:
        return self._roms[name]

    def primed_read(self, ident: str) -> PrimedRead | None:
        return next((p for p in self.primed if p.ident == ident), None)

    def primed_first_read_by(self) -> dict[str, list[PrimedRead]]:
        """Per cell, the primed-register value wires it is the first to read (declare them
        right before it: their source is computed earlier in the evaluation order)."""
        out: dict[str, list[PrimedRead]] = {}
        seen: set[str] = set()
        for cp in self.cells:
            for r in cp.reads:
                pr = self.primed_read(r.ident)
                if pr is not None and pr.ident not in seen:
                    out.setdefault(cp.name, []).append(pr)
                    seen.add(pr.ident)
        return out

    def stage_updates(self, k: int) -> StageUpdates:
        """What the end of stage k loads: products, cell values, sticky flags, and at the last
        stage the state registers and the output codes."""
        moves: list[Move] = []
        # shared: the units' product registers load every cycle; shift-adds have their own
        moves += [Move(self.by_name[p].p, self.by_name[p].e) for p in self.sched.products_in(k)
                  if not self.shared or p in self.shift_adds]
        flags = []
        for name in self.sched.cells_in(k):
            cp = self.by_name[name]
            if cp.registered:
                reg = self.value_register(name)
                if reg is None:
                    moves.append(Move(cp.n, cp.q))
                else:  # a shared register: the value in its low bits
                    w = cp.cell.out.width
                    moves.append(Move(reg[0], cp.q, None if w == reg[1] else w))
            if isinstance(cp.cell, Cell) and cp.cell.check is not None:
                flags.append((cp.cell.flag, f"ov_{name}"))
        last = k == self.S
        if last:
            moves += [Move(f"s_{r.name}", self.end_value(r.src)) for r in self.nl.registers]
            moves += [Move(f"o_{o}", self.end_value(o)) for o in self.nl.outputs]
        return StageUpdates(k, moves, flags, last)

    @property
    def reset_registers(self) -> list[tuple[str, int]]:
        """(register, width) cleared by reset besides the sequencer: state and outputs."""
        nl = self.nl
        return ([(f"s_{r.name}", r.word.width) for r in nl.registers]
                + [(f"o_{o}", nl.cell(o).out.width) for o in nl.outputs])

    def end_value(self, name: str) -> str:
        """A cell's value at the end of the period (state updates, outputs)."""
        return f"q_{name}" if self.sched.stage_of(name) == self.S else f"n_{name}"

    # --- interface -----------------------------------------------------------------------------
    @property
    def latency(self) -> int:
        """L: one axis's cycles from start to done."""
        return self.sched.latency

    @property
    def axes_latency(self) -> int:
        """L + (n − 1)·II: the cycles from start to done of all n axes (one axis: L)."""
        return self.latency + (self.axes - 1) * self.ii

    @property
    def flag_ports(self) -> list[FlagPort]:
        n = self.nl.n_flags
        if n <= MAX_PORT_BITS:
            return [FlagPort("flags", 0, n)]
        return [FlagPort(f"flags_{i}", lo, min(MAX_PORT_BITS, n - lo))
                for i, lo in enumerate(range(0, n, MAX_PORT_BITS))]

    def ports(self) -> list[Port]:
        nl = self.nl
        out = [Port("clk", False, None, "clock of the loop (40 MHz top-level clock)",
                    "clock"),
               Port("reset", False, None, "synchronous reset, active high", "Boolean"),
               Port("enable", False, None, "clock enable (the enable chain)", "Boolean"),
               Port("start", False, None, "one-cycle strobe: input codes valid", "Boolean")]
        n = self.axes
        if n > 1:
            out[-1] = Port("start", False, None, f"one-cycle strobe: the input codes of all "
                           f"{n} axes written", "Boolean")
            out.append(Port("in_we", False, None, "write the input codes below as axis "
                            "in_axis's (one axis per enabled cycle)", "Boolean"))
            out.append(Port("in_axis", False, self.aw, f"axis 0..{n - 1} the input codes are "
                            "for", labview_fxp(Word(self.aw, False, 0))))
        for i in nl.inputs:
            out.append(Port(i.name, False, i.word.width, i.doc or "input code",
                            labview_fxp(i.word)))
        if n > 1:
            out.append(Port("out_axis", False, self.aw, f"axis 0..{n - 1} whose output "
                            "codes and flags the outputs show", labview_fxp(Word(self.aw,
                                                                                False, 0))))
        out.append(Port("done", True, None, f"high for one enabled cycle, "
                        f"{self.axes_latency} cycles after start: outputs valid", "Boolean"))
        for o in nl.outputs:
            w = nl.cell(o).out
            out.append(Port(o, True, w.width, nl.cell(o).doc or "output code",
                            labview_fxp(w)))
        for fp in self.flag_ports:
            hi = fp.lo + fp.width - 1
            out.append(Port(fp.name, True, fp.width, f"sticky overflow flags of cells "
                            f"{fp.lo}..{hi} (bit j: cell {fp.lo}+j saturated or wrapped)",
                            labview_fxp(Word(fp.width, False, 0))))
        return out

    def code_ranges(self) -> list[tuple[str, int, int]]:
        """(port, lowest, highest code) of every input and output code (testbench checks)."""
        nl = self.nl
        words = [(i.name, i.word) for i in nl.inputs] + [(o, nl.cell(o).out)
                                                          for o in nl.outputs]
        return [(name, w.raw_min, w.raw_max) for name, w in words]

    def about(self) -> list[str]:
        """The header text of the generated HDL: timing, interface and port table."""
        o = self.opts
        L, S = self.latency, self.S
        ns = L * 1e9 / o.clock_hz
        if self.axes > 1:
            return self._about_axes()
        lines = [
            f"Timing: start high in cycle 0 (the input codes are captured at its end), stages "
            f"1..{S} compute,",
            f"done is high in cycle {L}: latency L = {L} cycles ({ns:g} ns at "
            f"{o.clock_hz / 1e6:g} MHz; {o.period_cycles} cycles per",
            f"control period). The next start may come in the cycle done is high: at most one "
            f"period every {L}",
            f"cycles ({o.clock_hz / L / 1e3:.0f} kHz). A start while busy is ignored. While "
            "enable is low nothing changes",
            "(latency counts enabled cycles). Every product is registered (the DSP48E M/P "
            "register); rounding,",
            f"fitting, additions and subtractions chain up to {self.sched.max_levels} logic "
            "levels per stage. The output",
            "codes hold from done to the next done; the sticky overflow flags (bit j = cell j "
            "saturated or",
            "wrapped since reset) are valid with done.",
            "",
        ]
        if self.shift_adds:
            n = len(self.shift_adds)
            adders = sum(s.adders for s in self.shift_adds.values())
            lines += [
                f"Shift-adds (const_mult = {o.const_mult}): {n} product(s) by a constant "
                f"computed as sums of the operand",
                f"shifted by the constant's canonical signed digits ({adders} adders; "
                "registered like a product):",
                *("  " + t for t in textwrap.wrap(", ".join(self.shift_adds), 92)),
                "",
            ]
        if self.shared:
            units = ", ".join(f"{u.name} {u.a_width}x{u.b_width} ({len(u.issues)} products)"
                              for u in self.units)
            regs = self.sched.register_widths
            lines += [
                f"Resource-shared: {len(self.units)} multiplier unit(s) ({units}; "
                f"{self.sched.dsp48e} DSP48E),",
                "each product issued in its stage through the unit's port multiplexers; the "
                "values that outlive",
                f"their stage share {len(regs)} registers by lifetime ({sum(regs)} bits).",
                "",
            ]
        lines.append("Ports:")
        for p in self.ports():
            rng = f"[{p.width - 1}:0]" if p.width else ""
            lines.append(f"  {p.name:8s} {'out' if p.out else 'in '} {rng:7s} {p.doc}")
        return lines

    def _about_axes(self) -> list[str]:
        """The header text of a datapath of several axes: timing, memories and ports."""
        o, n, ii, L, S = self.opts, self.axes, self.ii, self.latency, self.S
        LN = self.axes_latency
        lines = [
            f"Axes: FXPB_N_AXES {n} master-slave axis pairs, time-multiplexed through this one "
            "datapath. Before",
            "start the host writes each axis's input codes (in_we high, in_axis = the axis, one "
            "axis per enabled",
            "cycle). start high in cycle 0: axis 0 enters (its codes are read at the end of "
            "that cycle), axis a in",
            f"cycle a*II, II = {ii} cycles; each axis computes in stages 1..{S} (L = {L} "
            "cycles). done is high in cycle",
            f"L + (n-1)*II = {L} + {n - 1}*{ii} = {LN} ({LN * 1e9 / o.clock_hz:g} ns at "
            f"{o.clock_hz / 1e6:g} MHz; {o.period_cycles} cycles per control period); the next",
            "start may come in the cycle done is high. A start while busy is ignored. While "
            "enable is low nothing",
            "changes (latency counts enabled cycles). From done to the next done out_axis "
            "selects the axis whose",
            "output codes the outputs show (read combinationally; two banks: held to the next "
            "done) and whose",
            "sticky flags (bit j = cell j saturated or wrapped since reset) show; the flags are "
            "valid with done.",
            "II is the shortest interval at which no axis overwrites a value another axis still "
            "reads (and, on a",
            "resource-shared datapath, no two axes issue to one multiplier in a cycle). Per axis "
            "the state registers",
            f"({1 << self.aw} words) and the output codes ({2 << self.aw}: two banks) live in "
            "memories indexed by the axis (no reset: LUT RAM",
            "where the tool maps them; pm holds one bit per axis, set once the axis has run, and "
            "an axis that has not",
            "reads 0), the sticky flags in one register per axis; the datapath's stage registers "
            "exist once.",
            "",
        ]
        if self.shared:
            units = ", ".join(f"{u.name} {u.a_width}x{u.b_width} ({len(u.issues)} products)"
                              for u in self.units)
            lines += [f"Resource-shared: {len(self.units)} multiplier unit(s) ({units}; "
                      f"{self.sched.dsp48e} DSP48E).", ""]
        lines.append("Ports:")
        for p in self.ports():
            rng = f"[{p.width - 1}:0]" if p.width else ""
            lines.append(f"  {p.name:8s} {'out' if p.out else 'in '} {rng:7s} {p.doc}")
        return lines

    def title(self, language: str) -> str:
        kind = (f"Resource-shared fixed-point datapath ({len(self.units)} multiplier unit"
                f"{'s' if len(self.units) != 1 else ''})" if self.shared else
                "Fully parallel fixed-point datapath")
        return f"{kind} of the controller ({language})."

    @property
    def registered_cells(self) -> list[CellPlan]:
        return [cp for cp in self.cells if cp.registered]


def _value(nl: Netlist, sched: Schedule, name: str, stage: int) -> tuple[str, Src]:
    """The vector holding value ``name`` as read in ``stage`` (module doc, signal names), and
    what it is."""
    k = nl.kind(name)
    if k is Kind.INPUT:
        return f"r_{name}", Src.INPUT
    if k in (Kind.CONST, Kind.TABLE):  # a table is read through its cells' ROMs
        return f"K_{name}", Src.CONST
    if k is Kind.REGISTER:
        reg = nl[name]
        assert isinstance(reg, Register)
        return (f"v_{name}_{stage}", Src.PRIMED) if reg.prime else (f"s_{name}", Src.STATE)
    return (f"q_{name}", Src.COMB) if sched.stage_of(name) == stage else (f"n_{name}", Src.REG)


def _registered(nl: Netlist, sched: Schedule) -> set[str]:
    """The cells read in a later stage than their own (operands, state updates, outputs):
    their values need a register n_<name>."""
    out = set()
    for c in nl.computing:
        slot = sched.slots[c.name]
        at = slot.product_stage if slot.product_stage is not None else slot.stage
        for o in c.operands:
            src = o.src
            if o.kind is Kind.REGISTER:
                reg = nl[src]
                assert isinstance(reg, Register)
                if not reg.prime:
                    continue
                src = reg.src  # a primed read: its source on the first period
            elif o.kind not in (Kind.CELL, Kind.LOGIC):
                continue
            if sched.stage_of(src) < at:
                out.add(src)
    for name in [r.src for r in nl.registers] + list(nl.outputs):
        if sched.stage_of(name) < sched.stages:
            out.add(name)
    return out


def _primed_reads(nl: Netlist, sched: Schedule, cells: tuple[CellPlan, ...]
                  ) -> tuple[PrimedRead, ...]:
    """``v_<register>_<stage>`` of every primed register read, in first-read order."""
    out: dict[str, PrimedRead] = {}
    for cp in cells:
        at = cp.product_stage if cp.product_stage is not None else cp.stage
        for o, r in zip(cp.cell.operands, cp.reads, strict=True):
            if r.how is Src.PRIMED and r.ident not in out:
                reg = nl[o.src]
                assert isinstance(reg, Register)
                out[r.ident] = PrimedRead(r.ident, o.src, f"s_{o.src}",
                                          _value(nl, sched, reg.src, at)[0], reg.word.width)
    return tuple(out.values())


def _check_names(nl: Netlist) -> None:
    names = [*(i.name for i in nl.inputs), *(k.name for k in nl.consts),
             *(t.name for t in nl.tables), *(r.name for r in nl.registers),
             *(c.name for c in nl.computing)]
    seen: dict[str, str] = {}
    for n in names:
        if not _VHDL_IDENT.fullmatch(n):
            raise UserError(f"HDL targets: node name '{n}' is not an HDL identifier (a "
                            "letter, then letters, digits and single inner underscores); "
                            "rename the node")
        key = n.lower()
        if key in seen:
            raise UserError(f"HDL targets: node names '{seen[key]}' and '{n}' differ only "
                            "in case (VHDL ignores case); rename one")
        seen[key] = n
    for n in [*(i.name for i in nl.inputs), *nl.outputs]:
        if n.lower() in RESERVED or n.lower() in CONTROL_PORTS:
            raise UserError(f"HDL targets: I/O node '{n}' would be a port named after a "
                            "reserved word or a control port; rename the node")


class HdlTarget(Target):
    """What the Verilog and VHDL targets share: the plan (schedule, ports, stage updates) and
    the language-neutral part of the template context."""

    language: ClassVar[str] = ""  #: the dialect, named in the file header

    def __init__(self, netlist: Netlist, options: TargetOptions) -> None:
        super().__init__(netlist, options)
        self.plan = HdlPlan(netlist, options, options.max_levels)

    def common_context(self) -> dict[str, object]:
        plan, nl, o = self.plan, self.netlist, self.options
        return {
            "header": header_lines(nl, o, plan.title(self.language)),
            "design_hash": nl.design_hash,
            "about": plan.about(),
            "latency": plan.latency, "stages": plan.S,
            "n_flags": nl.n_flags,
            "has_primed": nl.has_primed,
            "flag_names": list(nl.flag_names),
            "flag_ports": plan.flag_ports,
            "outputs": [(o_, f"o_{o_}" if plan.axes == 1 else f"y_{o_}") for o_ in nl.outputs],
            "axes": plan.axes, "ii": plan.ii, "aw": plan.aw,
            "gw": max(1, (plan.ii - 1).bit_length()),
            "axes_latency": plan.axes_latency,
            "inputs": [(i.name, i.word.width) for i in nl.inputs],
            "output_words": [(o_, nl.cell(o_).out.width) for o_ in nl.outputs],
            "columns": vector_columns(nl),
            "code_ranges": plan.code_ranges(),
            "half_period_ns": f"{500e6 / o.clock_hz:g}",
            "clock_mhz_str": f"{o.clock_hz / 1e6:g}",
        }


class EventDrivenTestbench(Testbench):
    """The step policy of the event-driven simulators (Icarus, GHDL): the stress set and the
    first 20,000 steps of each scenario; on a resource-shared datapath, whose shared
    registers change every cycle, 6,000 steps of each scenario (the scenarios start with
    5,000 steps at rest) and 2,000 of the stress set."""

    max_steps = 20_000
    max_steps_shared = 6_000
    stress_steps_shared = 2_000


def labview_fxp(w: Word) -> str:
    """The LabVIEW FPGA fixed-point terminal type of a port word: FXP <±WL,IWL> / <+WL,IWL>."""
    return f"FXP {'<±' if w.signed else '<+'}{w.width},{w.iwl}>"


def bits(v: int, width: int) -> str:
    """Two's complement bit string of ``v`` in ``width`` bits (MSB first)."""
    if not -(1 << width) <= v < (1 << width):
        raise ValueError(f"{v} does not fit {width} bits")
    return format(v & ((1 << width) - 1), f"0{width}b")


_ASCII = {"−": "-", "–": "-", "—": "-", "·": "*", "×": "x", "±": "+-", "≤": "<=", "≥": ">=",
          "≈": "~", "α": "alpha", "β": "beta", "ω": "omega", "∫": "int ", "→": "->",
          "\u0302": "^", "\u0307": "'", "\u0304": "bar", "µ": "u", "ẋ": "x'"}


def ascii_text(text: str) -> str:
    """HDL files in plain ASCII (VHDL-93 takes Latin-1 only, even in comments; vendor tools
    prefer ASCII): the paper's symbols spelled out, ``<±W,I>`` as ``<+-W,I>``, any other
    character (a user's node docs) as ``<U+XXXX>``."""
    out = []
    for ch in unicodedata.normalize("NFKD", text):
        if ord(ch) < 128:
            out.append(ch)
        elif ch in _ASCII:
            out.append(_ASCII[ch])
        else:
            out.append(f"<U+{ord(ch):04X}>")
    return "".join(out)


def axis_interval(plan: HdlPlan) -> int:
    """The smallest II (cycles between two axes entering) at which axes overlap safely: every
    register's occupied cycles (write stage, last read] of all its values distinct modulo II
    (no axis overwrites a value another still reads), and on the shared datapath every unit's
    issue stages distinct modulo II (no two axes on one multiplier in a cycle). At most the
    latency L (one axis after the other)."""
    occ = plan.occupancy()
    issues = [[st for _, st, _, _ in u.issues] for u in plan.units]
    for ii in range(1, plan.latency + 1):
        ok = True
        for spans in occ.values():
            cycles = [c for w, e in spans for c in range(w + 1, e + 1)]
            if len({c % ii for c in cycles}) != len(cycles):
                ok = False
                break
        if ok and all(len({st % ii for st in sts}) == len(sts) for sts in issues):
            return ii
    return plan.latency
