"""The stage schedule of the fully parallel HDL datapath (one operator per cell).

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
an addition, subtraction, negation or clamp is one level; rounding that adds a bias (half-up,
half-even) one more; a saturation check (compare and select) one more; truncation, wrapping
and exact shifts are wiring (0). A stage chains cells up to ``max_levels`` levels; the
hardware report measures the real depth of the synthesized netlist in LUTs and carry cells.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..fixedpoint.fxtype import Overflow, Round
from ..model.graph import Op
from .netlist import Cell, Kind, Netlist, Prime

#: default levels chained in one stage (an add, its rounding and its saturation = 3 levels)
MAX_LEVELS = 6


def quantizer_levels(c: Cell) -> int:
    """Levels of a cell's rounding and fitting (module doc)."""
    rnd = 1 if c.shift > 0 and c.rnd is not Round.TRUNCATE else 0
    fit = 1 if c.can_overflow and c.ovf is Overflow.SATURATE else 0
    return rnd + fit


def op_levels(c: Cell) -> int:
    """Levels of the operation itself (products: 0, they take a stage of their own)."""
    return 0 if c.op is Op.MUL else 1


@dataclass(frozen=True)
class Slot:
    """Where a cell is computed: its stage, the levels it settles at within the stage, and
    for a product the stage whose end registers the exact product."""

    stage: int
    level: int
    product_stage: int | None = None


@dataclass(frozen=True)
class Schedule:
    """Stages of every cell of a netlist (module doc)."""

    slots: dict[str, Slot]
    stages: int  #: S, the number of compute stages
    max_levels: int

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


def schedule(nl: Netlist, max_levels: int = MAX_LEVELS) -> Schedule:
    """ASAP schedule of the cells in evaluation order, chaining up to ``max_levels``."""
    if max_levels < 2:
        raise ValueError("max_levels must be at least 2 (a cell with its quantizer)")
    ready: dict[str, tuple[int, int]] = {}  # value → (stage, level) where it can be read
    for name in (*(i.name for i in nl.inputs), *(k.name for k in nl.consts),
                 *(r.name for r in nl.registers)):
        ready[name] = (1, 0)  # captured inputs, constants and state: from stage 1 on
    slots: dict[str, Slot] = {}
    for st in nl.order:
        if isinstance(st, Prime):
            # a primed register reads its source on the first period: both must be ready
            ready[st.register] = max(ready[st.register], ready[st.src])
            continue
        c = st
        times = [ready[o.src] for o in c.operands if o.kind is not Kind.CONST] or [(1, 0)]
        q = quantizer_levels(c)
        if c.op is Op.MUL:
            ps = max(s if lv == 0 else s + 1 for s, lv in times)
            slot = Slot(ps + 1, q, ps)
        else:
            s, lv = max(times)
            cost = op_levels(c) + q
            slot = Slot(s, lv + cost) if lv + cost <= max_levels else Slot(s + 1, cost)
        slots[c.name] = slot
        ready[c.name] = (slot.stage, slot.level)
    stages = max((s.stage for s in slots.values()), default=1)
    return Schedule(slots, stages, max_levels)
