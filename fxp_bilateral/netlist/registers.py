"""Registers by lifetime (left-edge) of the resource-shared HDL datapath: a value read in a
later stage than its own lives from the end of its stage to its last read (the end of the
period for state updates and outputs); values whose lifetimes do not overlap share one
register, preferring registers of close width; a register is as wide as its widest value, a
narrower value uses its low bits."""

from __future__ import annotations

import dataclasses

from .netlist import Kind, Netlist, Prime
from .timing import Schedule


def value_reads(nl: Netlist, sched: Schedule) -> dict[str, list[int]]:
    """Per cell: the stages in which its value is read (a product's operands in its issue
    stage; the end of the period, stage S, for state sources and outputs)."""
    reads: dict[str, list[int]] = {c.name: [] for c in nl.computing}
    primed = {st.register: st.src for st in nl.order if isinstance(st, Prime)}
    for c in nl.computing:
        slot = sched.slots[c.name]
        at = slot.product_stage if slot.product_stage is not None else slot.stage
        for o in c.operands:
            if o.kind in (Kind.CELL, Kind.LOGIC):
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
    for c in nl.computing:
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
    return dataclasses.replace(sched, registers=tuple(tuple(v) for _, _, v in regs),
                               register_widths=tuple(w for _, w, _ in regs))
