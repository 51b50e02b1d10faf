"""The list scheduler of the HDL datapath: the netlist's cells in stages, every product on
its own multiplier (fully parallel) or on N shared multiplier units.

Timing model (:mod:`.stages`): stages (cycles) 1..S between
``start`` and ``done``, every product issued in a stage from registered operands, its exact
product in the unit's product register at the end of that stage (the DSP48E's M/P register),
its rounding and fitting in the next stage, chained with additions, subtractions and
quantizers up to ``max_levels`` logic levels per stage. The fully parallel datapath is the
schedule without a unit limit (ASAP); with N units:

* **list scheduling** of the products onto ``n_units`` units (a unit takes one product per
  stage and is pipelined): each stage, the ready products with the longest path to the end of
  the period go first (ties: the evaluation order), so L(N) stays near the critical path;
* **binding**: a product goes to the free unit whose port widths grow least (products of
  similar widths share a unit); the wider operand feeds port A (the DSP48E's 25-bit port);
* a **unit** is as wide as the widest operands bound to it: a narrower operand enters sign
  extended (a signed word) or zero extended (an unsigned word, read as a signed word one bit
  wider), so the unit's product equals the exact product and its low ``exact.width`` bits are
  the cell's exact result;
* **registers by lifetime** (:mod:`.registers`);
* a product by a constant computed as a **shift-add** (``shift_adds``, :mod:`.csd`) issues in
  the first stage its operand is registered, like a product of the parallel datapath, and
  takes no unit: its adder tree and its own product register stand in for the multiplier.

The latency L(N) must fit the control period (Ts · clock): :func:`.share.shared_schedule`
refuses with the smallest N that fits.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

from ..errors import UserError
from .dsp import dsp48e_count
from .ir import products, programs
from .netlist import Cell, Kind, Netlist, Prime
from .registers import allocate_registers
from .timing import MAX_LEVELS, Schedule, Slot, Unit, cell_levels


@dataclass
class _UnitBuild:
    index: int
    products: list[str] = field(default_factory=list)
    a: int = 0
    b: int = 0
    busy: set[int] = field(default_factory=set)


def _heights(nl: Netlist) -> dict[str, int]:
    """Per cell: the products on its longest path to the end of the period (2 stages each:
    issue and quantize), the list scheduler's priority."""
    consumers: dict[str, list[str]] = {c.name: [] for c in nl.computing}
    primed = {st.register: st.src for st in nl.order if isinstance(st, Prime)}
    for c in nl.computing:
        for o in c.operands:
            src = primed.get(o.src, o.src) if o.kind is Kind.REGISTER else o.src
            if src in consumers:
                consumers[src].append(c.name)
    h: dict[str, int] = {}
    multiplies = {c.name for c in products(nl)}
    for c in reversed(nl.computing):
        w = 2 if c.name in multiplies else 0
        h[c.name] = w + max((h[x] for x in consumers[c.name]), default=0)
    return h


def operand_widths(c: Cell) -> tuple[int, int, bool]:
    """(port A width, port B width, swapped) of a product: the wider operand on A."""
    wa, wb = (o.word.signed_width for o in c.operands)
    return (wb, wa, True) if wb > wa else (wa, wb, False)


def _binding_cost(u: _UnitBuild, wa: int, wb: int) -> tuple[int, ...]:
    """Binding a product of port widths wa × wb to unit u: DSP48E added, then port bits
    added (similar widths together), then units in use first, then the lowest index."""
    grow = dsp48e_count(max(u.a, wa), max(u.b, wb)) - (dsp48e_count(u.a, u.b)
                                                       if u.products else 0)
    return (grow, max(u.a, wa) - u.a + max(u.b, wb) - u.b, 0 if u.products else 1, u.index)


def list_schedule(nl: Netlist, n_units: int | None, max_levels: int = MAX_LEVELS,
                  wide_units: int | None = None,
                  shift_adds: frozenset[str] = frozenset()) -> Schedule:
    """Stages of every cell with at most ``n_units`` products issued per stage (None: no
    limit, the fully parallel datapath's ASAP schedule). With ``wide_units = k``, only the
    first k units take products wider than one DSP48E (25 × 18); None: any unit takes any.
    The products named in ``shift_adds`` take no unit (module doc)."""
    if max_levels < 2:
        raise ValueError("max_levels must be at least 2 (a cell with its quantizer)")
    if n_units is not None and n_units < 1:
        raise UserError(f"dsp = {n_units}: give at least 1 multiplier unit (0: parallel)")
    ready: dict[str, tuple[int, int]] = {}  # value → (stage, level) where it can be read
    for name in (*(i.name for i in nl.inputs), *(k.name for k in nl.consts),
                 *(t.name for t in nl.tables), *(r.name for r in nl.registers if not r.prime)):
        ready[name] = (1, 0)  # captured inputs, constants and state: from stage 1 on
    order = list(nl.order)
    done: set[int] = set()
    heights = _heights(nl)
    progs = {p.name: p for p in programs(nl)}
    per_axis = frozenset(k.name for k in nl.per_axis)  # read through an axis multiplexer
    slots: dict[str, Slot] = {}
    units = [_UnitBuild(i) for i in range(n_units or 0)]
    swapped: set[str] = set()
    t = 1
    while len(done) < len(order):
        changed = True
        while changed:  # place every step whose operands are known, in evaluation order
            changed = False
            for i, st in enumerate(order):
                if i in done:
                    continue
                if isinstance(st, Prime):
                    if st.src in ready:  # the register reads its source on the first period
                        ready[st.register] = max((1, 0), ready[st.src])
                        done.add(i)
                        changed = True
                    continue
                if progs[st.name].multiplies or any(o.src not in ready for o in st.operands):
                    continue
                times = [ready[o.src] for o in st.operands
                         if o.kind not in (Kind.CONST, Kind.TABLE)]
                s, lv = max(times or [(1, 0)])
                cost = cell_levels(progs[st.name], per_axis)
                slot = Slot(s, lv + cost) if lv + cost <= max_levels else Slot(s + 1, cost)
                slots[st.name] = slot
                ready[st.name] = (slot.stage, slot.level)
                done.add(i)
                changed = True
        # the products that can issue in stage t, longest path first
        cand = []
        for i, st in enumerate(order):
            if i in done or not isinstance(st, Cell) or not progs[st.name].multiplies:
                continue
            if any(o.src not in ready for o in st.operands):
                continue
            issue = max([s if lv == 0 else s + 1 for s, lv in
                         (ready[o.src] for o in st.operands if o.kind is not Kind.CONST)] or [1])
            if issue <= t:
                cand.append((-heights[st.name], i, st))
        for _, i, c in sorted(cand, key=lambda x: (x[0], x[1])):
            unit = None
            if units and c.name not in shift_adds:
                wa, wb, sw = operand_widths(c)
                wide = dsp48e_count(wa, wb) > 1
                free = [u for u in units if t not in u.busy and not (
                    wide and wide_units is not None and u.index >= wide_units)]
                if not free:
                    continue

                unit = min(free, key=functools.partial(_binding_cost, wa=wa, wb=wb))
                unit.products.append(c.name)
                unit.a, unit.b = max(unit.a, wa), max(unit.b, wb)
                unit.busy.add(t)
                if sw:
                    swapped.add(c.name)
            assert isinstance(c, Cell)
            level = cell_levels(progs[c.name], per_axis)  # the product's quantizer
            slots[c.name] = Slot(t + 1, level, t, None if unit is None else unit.index)
            ready[c.name] = (t + 1, level)
            done.add(i)
        t += 1
        if t > 100_000:
            raise RuntimeError("scheduler did not converge")
    slots = {c.name: slots[c.name] for c in nl.computing}  # evaluation order
    stages = max((s.stage for s in slots.values()), default=1)
    built = None
    if n_units is not None:
        built = tuple(Unit(u.index, tuple(u.products), u.a, u.b,
                           frozenset(p for p in u.products if p in swapped))
                      for u in units if u.products)
    sched = Schedule(slots, stages, max_levels, built, shift_adds=shift_adds)
    return sched if n_units is None else allocate_registers(nl, sched)


def schedule(nl: Netlist, max_levels: int = MAX_LEVELS,
             shift_adds: frozenset[str] = frozenset()) -> Schedule:
    """The fully parallel datapath: ASAP, every product in the first stage its operands are
    registered, chaining up to ``max_levels`` levels (the list scheduler without a limit)."""
    return list_schedule(nl, None, max_levels, shift_adds=shift_adds)
