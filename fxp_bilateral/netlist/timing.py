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

Logic depth is counted in *levels*, a carry chain plus the LUT around it, per operation:
an addition, subtraction, negation, clamp, comparison, select or Boolean gate is one level,
abs, min and max two, a table read five (:data:`OP_LEVELS`); rounding that adds a bias
(half-up, half-even) one more; a saturation check (compare and select) one more; truncation,
wrapping and exact shifts are wiring (0). A stage chains cells up to ``max_levels`` levels; the
hardware report measures the real depth of the synthesized netlist in LUTs and carry cells.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..model.graph import Op
from .dsp import dsp48e_count
from .netlist import Cell, Logic
from .steps import AddBias, Saturate

#: default levels chained in one stage (an add, its rounding and its saturation = 3 levels)
MAX_LEVELS = 6


#: logic levels of each quantization step (module doc): a bias adder and a saturation
#: (compare and select) are one level each; shifts, wrapping and slices are wiring
STEP_LEVELS: dict[type, int] = {AddBias: 1, Saturate: 1}


#: logic levels of the operations (products: 0, they take a stage of their own): an adder,
#: a comparison, a select or a Boolean gate is one level; abs, min and max a comparison (or
#: a negation) and a select, sign a comparison with 0 and a select of constants; a table read
#: clamps its index (2), takes the smaller of the grid point and N − 2 (2) and reads the ROM,
#: TFRAC subtracts instead (1)
OP_LEVELS: dict[Op, int] = {Op.MUL: 0, Op.ABS: 2, Op.SIGN: 2, Op.MIN: 2, Op.MAX: 2, Op.TVAL: 5,
                            Op.TDELTA: 5, Op.TFRAC: 5}


def quantizer_levels(c: Cell | Logic) -> int:
    """Levels of a cell's quantization steps (a Boolean: none)."""
    return 0 if isinstance(c, Logic) else sum(STEP_LEVELS.get(type(st), 0) for st in c.q.steps)


def op_levels(c: Cell | Logic) -> int:
    """Levels of the operation itself (:data:`OP_LEVELS`; 1 for the others; the segment of
    N breakpoints its comparisons and a tree of ⌈log2(N − 1)⌉ selects)."""
    if c.op is Op.SEG:
        assert isinstance(c, Cell) and c.index is not None
        return 1 + (c.index.n - 2).bit_length()
    return OP_LEVELS.get(c.op, 1)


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
