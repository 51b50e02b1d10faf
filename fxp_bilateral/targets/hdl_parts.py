"""The records of the HDL datapath's plan (:class:`~.hdl.HdlPlan`): how a cell reads its
operands, what a stage's end loads, the shared units, the ports; the interface's fixed names
and the words reserved in VHDL and Verilog."""

from __future__ import annotations

import re
from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol

from ..netlist.csd import ShiftAdd
from ..netlist.netlist import Cell, Logic, Netlist, Word
from ..netlist.timing import Schedule
from .base import TargetOptions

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

#: an identifier VHDL-93 and Verilog both take (no leading, trailing or double underscore)
VHDL_IDENT = re.compile(r"[A-Za-z](_?[A-Za-z0-9])*")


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


def labview_fxp(w: Word) -> str:
    """The LabVIEW FPGA fixed-point terminal type of a port word: FXP <±WL,IWL> / <+WL,IWL>."""
    return f"FXP {'<±' if w.signed else '<+'}{w.width},{w.iwl}>"


class PlanView(Protocol):
    """What the axis schedule (:mod:`.hdl_axes`) and the interface (:mod:`.hdl_ports`) read
    of a :class:`~.hdl.HdlPlan`."""

    nl: Netlist
    opts: TargetOptions
    sched: Schedule
    S: int
    cells: tuple[CellPlan, ...]
    primed: tuple[PrimedRead, ...]
    units: tuple[UnitPlan, ...]
    shift_adds: dict[str, ShiftAdd]
    axes: int
    aw: int
    ii: int

    @property
    def shared(self) -> bool: ...

    @property
    def latency(self) -> int: ...

    @property
    def axes_latency(self) -> int: ...

    def register_name(self, k: int) -> str: ...

    def value_register(self, name: str) -> tuple[str, int] | None: ...

    def primed_read(self, ident: str) -> PrimedRead | None: ...
