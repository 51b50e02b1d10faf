"""The HDL datapath's stages: the timing model, the logic-level model and the schedule types.

Timing of one control period (cycles counted in enabled clock cycles):

* cycle 0: ``start`` is high; the input codes are captured at the end of it;
* cycles 1 … S (the *stages*): stage k computes its cells combinationally from values
  registered in earlier stages (or from cells of the same stage, chained), and registers them
  at its end. A product occupies a stage of its own: its operands come from registers and
  its exact product is registered at the end of the stage (the DSP48E's M/P register); its
  rounding and fitting are logic of the next stage, chained with what follows;
* at the end of stage S the state registers, the sticky flags and the output codes are
  updated and ``done`` goes high for cycle S + 1: the latency is L = S + 1 cycles, and the
  next ``start`` may come in the cycle ``done`` is high (one period every L cycles at most).

Logic depth is counted in *levels*, a carry chain plus the LUT around it, read off the cell's
program (:mod:`.ir`) primitive by primitive (:func:`prim_levels`): an addition, subtraction,
negation, comparison, select, Boolean gate or ROM read is one level; alignment, the table's
grid-point shift and the product itself are wiring (0: a product takes a stage of its own); a
rounding that adds a bias (half-up, half-even) one more, a saturation (compare and select) one
more, truncation, wrapping and exact shifts none. A primitive of constants only is folded
(0). A cell's levels are the longest path through its program (:func:`cell_levels`): an add,
comparison or select 1, abs, min and max 2, a clamp 3 (a comparison, then two
selects), sign 3, a table read 7 (the index's two clamps, the grid point's limit, the ROM
read), a segment of N breakpoints 1 + ⌈log2(N − 1)⌉, plus its quantizer's. A constant that
differs between the axes of a several-axis datapath is a multiplexer of the axes' values
(one level) where a stage reads it. A stage chains
cells up to ``max_levels`` levels; the hardware report measures the real depth of the
synthesized netlist in LUTs and carry cells.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import assert_never

from .dsp import dsp48e_count
from .ir import (
    Add,
    Align,
    CellProgram,
    Compare,
    FitTo,
    Gate,
    Lit,
    Mul,
    Neg,
    Prim,
    Ref,
    Report,
    RomRead,
    RoundTo,
    Select,
    ShiftDown,
    Sub,
    Val,
    reads,
    writes,
)
from .netlist import Kind
from .steps import AddBias, Saturate

#: default levels chained in one stage (an add, its rounding and its saturation = 3 levels)
MAX_LEVELS = 6


#: logic levels of each quantization step (module doc): a bias adder and a saturation
#: (compare and select) are one level each; shifts, wrapping and slices are wiring
STEP_LEVELS: dict[type, int] = {AddBias: 1, Saturate: 1}


def _steps(*steps: object) -> int:
    return sum(STEP_LEVELS.get(type(st), 0) for st in steps if st is not None)


def prim_levels(p: Prim) -> int:
    """The levels of one primitive (module doc): the timing model's spelling of each."""
    match p:
        case Align() | ShiftDown() | Mul() | Report():
            return 0
        case Add() | Sub() | Neg() | Compare() | Gate() | Select() | RomRead():
            return 1
        case RoundTo(bias=bias, rounding=rounding):
            return _steps(bias, rounding)
        case FitTo(check=check, fit=fit):
            return _steps(check, fit)
        case _:
            assert_never(p)


def cell_levels(prog: CellProgram, per_axis: frozenset[str] = frozenset()) -> int:
    """The longest path through a cell's program, its quantizer included (module doc): its
    operands arrive at level 0, a value of constants only is folded; a per-axis constant
    (``per_axis``) arrives at level 1 (its multiplexer of the axes, from the stage's axis)."""
    at: dict[str, int | None] = {}

    def arrival(r: Ref) -> int | None:
        if isinstance(r, Val) and r.name in per_axis:
            return 1
        if isinstance(r, Lit) or (isinstance(r, Val) and r.kind in (Kind.CONST, Kind.TABLE)):
            return None  # a constant
        return 0 if isinstance(r, Val) else at[r.name]

    last = 0
    for p in prog.prims:
        ins = [x for x in map(arrival, reads(p)) if x is not None]
        level = max(ins) + prim_levels(p) if ins else None
        dst = writes(p)
        if dst is not None:
            at[dst.name] = level
        last = max(last, level or 0)
    return last


@dataclass(frozen=True)
class Unit:
    """A shared multiplier: the products bound to it (issue order), its port widths (signed)
    and the products whose operand b feeds port A (the wider one goes to A)."""

    index: int
    products: tuple[str, ...]
    a_width: int
    b_width: int
    swapped: frozenset[str]

    @property
    def p_width(self) -> int:
        return self.a_width + self.b_width

    @property
    def dsp48e(self) -> int:
        return dsp48e_count(self.a_width, self.b_width)


@dataclass(frozen=True)
class Slot:
    """Where a cell is computed: its stage, the levels it settles at within the stage, and
    for a product the stage whose end registers the exact product."""

    stage: int
    level: int
    product_stage: int | None = None
    unit: int | None = None  #: the shared multiplier unit of a product (shared datapath)


@dataclass(frozen=True)
class Schedule:
    """Stages of every cell of a netlist (module doc); for the resource-shared datapath
    (:mod:`.share`) also the multiplier units and the shared value registers."""

    slots: dict[str, Slot]
    stages: int  #: S, the number of compute stages
    max_levels: int
    units: tuple[Unit, ...] | None = None  #: None: one multiplier per product (parallel)
    registers: tuple[tuple[str, ...], ...] | None = None  #: values each register holds
    register_widths: tuple[int, ...] = ()
    #: products computed as shift-adds (``[hardware] const_mult``): no unit, no DSP48E
    shift_adds: frozenset[str] = frozenset()

    @property
    def shared(self) -> bool:
        return self.units is not None

    def register_of(self, name: str) -> int | None:
        """The shared register holding a cell's value (None: parallel, or not registered)."""
        for i, vals in enumerate(self.registers or ()):
            if name in vals:
                return i
        return None

    def unit_of(self, name: str) -> int | None:
        return self.slots[name].unit

    @property
    def dsp48e(self) -> int | None:
        """DSP48E slices of the shared units (None: parallel, see netlist.dsp)."""
        return None if self.units is None else sum(u.dsp48e for u in self.units)

    @property
    def latency(self) -> int:
        """Cycles from ``start`` to ``done`` (L = S + 1), also the shortest start interval."""
        return self.stages + 1

    def stage_of(self, name: str) -> int:
        return self.slots[name].stage

    def cells_in(self, k: int) -> list[str]:
        return [n for n, s in self.slots.items() if s.stage == k]

    def products_in(self, k: int) -> list[str]:
        return [n for n, s in self.slots.items() if s.product_stage == k]
