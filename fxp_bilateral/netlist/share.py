"""The resource-shared HDL datapath: the netlist's products on N shared multiplier units.

Timing model as the parallel datapath (:mod:`.schedule`): stages (cycles) 1..S between
``start`` and ``done``, every product issued in a stage from registered operands, its exact
product in the unit's product register at the end of that stage (the DSP48E's M/P register),
its rounding and fitting in the next stage, chained with additions, subtractions and
quantizers up to ``max_levels`` logic levels per stage. What changes:

* **list scheduling** of the products onto ``n_units`` units (a unit takes one product per
  stage and is pipelined): each stage, the ready products with the longest path to the end of
  the period go first (ties: the evaluation order), so L(N) stays near the critical path;
* **binding**: a product goes to the free unit whose port widths grow least (products of
  similar widths share a unit); the wider operand feeds port A (the DSP48E's 25-bit port);
* a **unit** is as wide as the widest operands bound to it: a narrower operand enters sign
  extended (a signed word) or zero extended (an unsigned word, read as a signed word one bit
  wider), so the unit's product equals the exact product and its low ``exact.width`` bits are
  the cell's exact result;
* **registers by lifetime** (left-edge): a value read in a later stage than its own lives
  from the end of its stage to its last read (the end of the period for state updates and
  outputs); values whose lifetimes do not overlap share one register, preferring registers
  of close width; a register is as wide as its widest value, a narrower value uses its low
  bits.

The latency L(N) must fit the control period (Ts · clock): :func:`shared_schedule` refuses
with the smallest N that fits.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

from ..errors import UserError
from ..model.graph import Op
from .dsp import dsp48e_count
from .netlist import Cell, Kind, Netlist, Prime
from .schedule import MAX_LEVELS, Schedule, Slot, op_levels, quantizer_levels


@dataclass
class _UnitBuild:
    index: int
    products: list[str] = field(default_factory=list)
    a: int = 0
    b: int = 0
    busy: set[int] = field(default_factory=set)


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


def _heights(nl: Netlist) -> dict[str, int]:
    """Per cell: the products on its longest path to the end of the period (2 stages each:
    issue and quantize), the list scheduler's priority."""
    consumers: dict[str, list[str]] = {c.name: [] for c in nl.cells}
    primed = {st.register: st.src for st in nl.order if isinstance(st, Prime)}
    for c in nl.cells:
        for o in c.operands:
            src = primed.get(o.src, o.src) if o.kind is Kind.REGISTER else o.src
            if src in consumers:
                consumers[src].append(c.name)
    h: dict[str, int] = {}
    for c in reversed(nl.cells):
        w = 2 if c.op is Op.MUL else 0
        h[c.name] = w + max((h[x] for x in consumers[c.name]), default=0)
    return h


def _operand_widths(c: Cell) -> tuple[int, int, bool]:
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
                  wide_units: int | None = None) -> Schedule:
    """Stages of every cell with at most ``n_units`` products issued per stage (None: no
    limit, the fully parallel datapath's ASAP schedule). With ``wide_units = k``, only the
    first k units take products wider than one DSP48E (25 × 18); None: any unit takes any."""
    if max_levels < 2:
        raise ValueError("max_levels must be at least 2 (a cell with its quantizer)")
    if n_units is not None and n_units < 1:
        raise UserError(f"dsp = {n_units}: give at least 1 multiplier unit (0: parallel)")
    ready: dict[str, tuple[int, int]] = {}  # value → (stage, level) where it can be read
    for name in (*(i.name for i in nl.inputs), *(k.name for k in nl.consts),
                 *(r.name for r in nl.registers if not r.prime)):
        ready[name] = (1, 0)  # captured inputs, constants and state: from stage 1 on
    order = list(nl.order)
    done: set[int] = set()
    heights = _heights(nl)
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
                if st.op is Op.MUL or any(o.src not in ready for o in st.operands):
                    continue
                times = [ready[o.src] for o in st.operands if o.kind is not Kind.CONST]
                s, lv = max(times or [(1, 0)])
                cost = op_levels(st) + quantizer_levels(st)
                slot = Slot(s, lv + cost) if lv + cost <= max_levels else Slot(s + 1, cost)
                slots[st.name] = slot
                ready[st.name] = (slot.stage, slot.level)
                done.add(i)
                changed = True
        # the products that can issue in stage t, longest path first
        cand = []
        for i, st in enumerate(order):
            if i in done or isinstance(st, Prime) or st.op is not Op.MUL:
                continue
            if any(o.src not in ready for o in st.operands):
                continue
            issue = max([s if lv == 0 else s + 1 for s, lv in
                         (ready[o.src] for o in st.operands if o.kind is not Kind.CONST)] or [1])
            if issue <= t:
                cand.append((-heights[st.name], i, st))
        for _, i, c in sorted(cand, key=lambda x: (x[0], x[1])):
            unit = None
            if units:
                wa, wb, sw = _operand_widths(c)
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
            slots[c.name] = Slot(t + 1, quantizer_levels(c), t,
                                 None if unit is None else unit.index)
            ready[c.name] = (t + 1, quantizer_levels(c))
            done.add(i)
        t += 1
        if t > 100_000:
            raise RuntimeError("scheduler did not converge")
    slots = {c.name: slots[c.name] for c in nl.cells}  # evaluation order
    stages = max((s.stage for s in slots.values()), default=1)
    built = None
    if n_units is not None:
        built = tuple(Unit(u.index, tuple(u.products), u.a, u.b,
                           frozenset(p for p in u.products if p in swapped))
                      for u in units if u.products)
    sched = Schedule(slots, stages, max_levels, built)
    return sched if n_units is None else allocate_registers(nl, sched)


def value_reads(nl: Netlist, sched: Schedule) -> dict[str, list[int]]:
    """Per cell: the stages in which its value is read (a product's operands in its issue
    stage; the end of the period, stage S, for state sources and outputs)."""
    reads: dict[str, list[int]] = {c.name: [] for c in nl.cells}
    primed = {st.register: st.src for st in nl.order if isinstance(st, Prime)}
    for c in nl.cells:
        slot = sched.slots[c.name]
        at = slot.product_stage if slot.product_stage is not None else slot.stage
        for o in c.operands:
            if o.kind is Kind.CELL:
                reads[o.src].append(at)
            elif o.kind is Kind.REGISTER and o.src in primed:
                reads[primed[o.src]].append(at)  # the first period reads the source
    for name in [r.src for r in nl.registers] + list(nl.outputs):
        reads[name].append(sched.stages)
    return reads


def allocate_registers(nl: Netlist, sched: Schedule) -> Schedule:
    """Left-edge allocation of the values that outlive their stage (module doc)."""
    reads = value_reads(nl, sched)
    live = []
    for c in nl.cells:
        s = sched.slots[c.name].stage
        later = [k for k in reads[c.name] if k > s]
        if later:
            live.append((s, max(later), c.out.width, c.name))
    regs: list[tuple[int, int, list[str]]] = []  # (last read, width, values)
    for start, last, w, name in sorted(live, key=lambda v: (v[0], -v[2], v[3])):
        free = [i for i, (end, _, _) in enumerate(regs) if end <= start]
        if free:
            i = min(free, key=lambda j: (abs(regs[j][1] - w) + (0 if regs[j][1] >= w else 1),
                                         j))
            end, width, vals = regs[i]
            regs[i] = (last, max(width, w), [*vals, name])
        else:
            regs.append((last, w, [name]))
    return Schedule(sched.slots, sched.stages, sched.max_levels, sched.units,
                    tuple(tuple(v) for _, _, v in regs), tuple(w for _, w, _ in regs))


def best_schedule(nl: Netlist, n_units: int, max_levels: int = MAX_LEVELS,
                  period_cycles: int | None = None) -> Schedule:
    """Of the bindings tried on ``n_units`` units (any unit takes any product; or k of the
    units take the products wider than one DSP48E), the one with the fewest DSP48E among
    those whose latency fits the period, then the shortest latency, then the fewest register
    bits: the units exist to save DSP48E, and the period has room. (A unit the schedule
    never needs is left out.)"""
    tries = [list_schedule(nl, n_units, max_levels)]
    if any(c.op is Op.MUL and dsp48e_count(*_operand_widths(c)[:2]) > 1 for c in nl.cells):
        tries += [list_schedule(nl, n_units, max_levels, k) for k in range(1, n_units)]
    fits = [s for s in tries if period_cycles is None or s.latency <= period_cycles] or tries
    return min(fits, key=lambda s: (s.dsp48e or 0, s.latency, sum(s.register_widths)))


def shared_schedule(nl: Netlist, n_units: int, max_levels: int = MAX_LEVELS,
                    period_cycles: int | None = None) -> Schedule:
    """The shared datapath's schedule; with ``period_cycles``, a UserError naming the
    smallest unit count whose latency fits the period when ``n_units`` does not."""
    s = best_schedule(nl, n_units, max_levels, period_cycles)
    if period_cycles is not None and s.latency > period_cycles:
        n_products = sum(1 for c in nl.cells if c.op is Op.MUL)
        for n in range(n_units + 1, max(n_products, n_units) + 1):
            if best_schedule(nl, n, max_levels, period_cycles).latency <= period_cycles:
                raise UserError(
                    f"dsp = {n_units}: the shared datapath's latency {s.latency} cycles "
                    f"exceeds the control period ({period_cycles} cycles); the smallest "
                    f"number of multiplier units that fits is {n} (set [hardware] dsp = {n})")
        par = list_schedule(nl, None, max_levels)
        raise UserError(
            f"dsp = {n_units}: latency {s.latency} cycles exceeds the control period "
            f"({period_cycles} cycles) with any number of units (parallel: {par.latency}); "
            "raise [hardware] clock_hz or the control period, or lower max_levels' "
            "chaining")
    return s
