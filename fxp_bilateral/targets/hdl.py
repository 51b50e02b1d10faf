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
import unicodedata
from typing import ClassVar

from ..config import MAX_AXES
from ..errors import UserError
from ..netlist.csd import ShiftAdd
from ..netlist.dsp import shift_adds
from ..netlist.ir import CellProgram, products, programs, roms
from ..netlist.ir import Rom as IrRom
from ..netlist.netlist import Cell, Kind, Logic, Netlist, Register
from ..netlist.schedule import schedule
from ..netlist.share import shared_schedule
from ..netlist.timing import MAX_LEVELS, Schedule
from .base import Target, TargetOptions, Testbench, header_lines, vector_columns
from .hdl_axes import axes_fit, axis_interval
from .hdl_parts import (
    CONTROL_PORTS,
    RESERVED,
    VHDL_IDENT,
    CellPlan,
    Move,
    PrimedRead,
    Read,
    Src,
    StageUpdates,
    UnitPlan,
)
from .hdl_ports import about, check_identifiers, code_ranges, flag_ports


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
        self.units = _unit_plans(self.sched, self.by_name)
        if self.shared:
            for cp in self.cells:  # the scheduler's lifetimes and the reads planned here agree
                assert cp.registered == (self.sched.register_of(cp.name) is not None), cp.name
        #: master-slave axis pairs time-multiplexed through this datapath (``[axes] n``)
        self.axes = opts.axes
        #: bits of an axis index
        self.aw = max(1, (self.axes - 1).bit_length())
        self.ii = axis_interval(self) if self.axes > 1 else self.latency
        _check_axes_fit(self, max_levels)
        check_identifiers(self)

    @property
    def shared(self) -> bool:
        """The resource-shared datapath (``[hardware] dsp = N``), not the parallel one."""
        return self.sched.shared

    def register_name(self, k: int) -> str:
        return f"R{k}"

    def value_register(self, name: str) -> tuple[str, int] | None:
        """(shared register, its width) holding a cell's value (shared datapath only)."""
        k = self.sched.register_of(name)
        return None if k is None else (self.register_name(k), self.sched.register_widths[k])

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
    if k is Kind.CONST and nl[name].per_axis:  # type: ignore[union-attr]
        return const_at_stage(name, stage), Src.CONST  # the entry of the stage's axis
    if k in (Kind.CONST, Kind.TABLE):  # a table is read through its cells' ROMs
        return f"K_{name}", Src.CONST
    if k is Kind.REGISTER:
        reg = nl[name]
        assert isinstance(reg, Register)
        return (f"v_{name}_{stage}", Src.PRIMED) if reg.prime else (f"s_{name}", Src.STATE)
    return (f"q_{name}", Src.COMB) if sched.stage_of(name) == stage else (f"n_{name}", Src.REG)


def const_at_stage(name: str, stage: int) -> str:
    """A per-axis constant as stage ``stage`` reads it: the entry of the axis in that stage
    (a multiplexer of the constants ``KA_<name>_<axis>``)."""
    return f"KS_{name}_{stage}"


def const_of_axis(name: str, axis: int) -> str:
    """A per-axis constant's value on ``axis``."""
    return f"KA_{name}_{axis}"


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
        if not VHDL_IDENT.fullmatch(n):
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


def _unit_plans(sched: Schedule, by_name: dict[str, CellPlan]) -> tuple[UnitPlan, ...]:
    """Per shared multiplier, the products it issues: stage and operands in A/B order."""
    out = []
    for u in sched.units or ():
        issues = []
        for name in u.products:
            cp = by_name[name]
            a, b = cp.reads
            if name in u.swapped:
                a, b = b, a
            stage = cp.product_stage
            assert stage is not None
            issues.append((name, stage, a, b))
        out.append(UnitPlan(u.index, u.a_width, u.b_width, tuple(issues)))
    return tuple(out)


def _check_axes_fit(plan: HdlPlan, max_levels: int) -> None:
    """Several axes: L + (n − 1)·II within the control period, else a UserError naming how
    many axes fit (and whether the parallel datapath serves them all)."""
    nl, opts = plan.nl, plan.opts
    if plan.axes_latency <= opts.period_cycles:
        return
    P, L, ii = opts.period_cycles, plan.latency, plan.ii
    most = min(MAX_AXES, axes_fit(P, L, ii))
    arch = f"{opts.dsp}-unit" if plan.shared else "parallel"
    hint = ""
    if plan.shared:
        par = HdlPlan(nl, dataclasses.replace(opts, dsp=0, axes=1), max_levels)
        if par.latency + (plan.axes - 1) * axis_interval(par) <= P:
            hint = ", or the parallel datapath (--dsp 0) serves all of them"
    raise UserError(
        f"[axes] n = {plan.axes}: the {arch} datapath needs L + (n-1)*II = {L} + "
        f"{plan.axes - 1}*{ii} = {plan.axes_latency} cycles, more than the {P}-cycle "
        f"control period; at most {most} axes fit{hint}")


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
            "about": about(plan),
            "latency": plan.latency, "stages": plan.S,
            "n_flags": nl.n_flags,
            "has_primed": nl.has_primed,
            "flag_names": list(nl.flag_names),
            "flag_ports": flag_ports(nl),
            "outputs": [(o_, f"o_{o_}" if plan.axes == 1 else f"y_{o_}") for o_ in nl.outputs],
            "axes": plan.axes, "ii": plan.ii, "aw": plan.aw,
            "gw": max(1, (plan.ii - 1).bit_length()),
            "axes_latency": plan.axes_latency,
            "inputs": [(i.name, i.word.width) for i in nl.inputs],
            "output_words": [(o_, nl.cell(o_).out.width) for o_ in nl.outputs],
            "columns": vector_columns(nl),
            "code_ranges": code_ranges(nl),
            "half_period_ns": f"{500e6 / o.clock_hz:g}",
            "clock_mhz_str": f"{o.clock_hz / 1e6:g}",
        }


class EventDrivenTestbench(Testbench):
    """The step policy of the event-driven simulators (Icarus, GHDL): the stress set and the
    first 20,000 steps of each scenario; on a resource-shared datapath, whose shared
    registers change every cycle, 6,000 steps of each scenario (the scenarios start with
    5,000 steps at rest) and 2,000 of the stress set; the first 2,000 steps of a directed
    set (Verilator, the C and the HLS C++ run all of it)."""

    max_steps = 20_000
    max_steps_shared = 6_000
    stress_steps_shared = 2_000
    directed_steps = 2_000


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


