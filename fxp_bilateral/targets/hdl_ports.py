"""The HDL datapath's interface: its ports, the header text of the generated files, the
check that every emitted identifier is distinct, and the declaration order of the primed
reads."""

from __future__ import annotations

import textwrap

from ..errors import UserError
from ..netlist.ir import Tmp, programs
from ..netlist.ir import reads as ir_reads
from ..netlist.ir import writes as ir_writes
from ..netlist.netlist import Netlist, Word
from ..templating import render
from .hdl_parts import (
    AXES_SIGNALS,
    HDL_WIRES,
    MAX_PORT_BITS,
    FlagPort,
    PlanView,
    Port,
    PrimedRead,
    labview_fxp,
)


def flag_ports(nl: Netlist) -> list[FlagPort]:
    """The sticky flags' ports: one, or ≤ 64-bit slices."""
    n = nl.n_flags
    if n <= MAX_PORT_BITS:
        return [FlagPort("flags", 0, n)]
    return [FlagPort(f"flags_{i}", lo, min(MAX_PORT_BITS, n - lo))
            for i, lo in enumerate(range(0, n, MAX_PORT_BITS))]


def ports(plan: PlanView) -> list[Port]:
    """The ports of the generated entity/module, in order (module doc of :mod:`.hdl`)."""
    nl = plan.nl
    out = [Port("clk", False, None, "clock of the loop (40 MHz top-level clock)",
                "clock"),
           Port("reset", False, None, "synchronous reset, active high", "Boolean"),
           Port("enable", False, None, "clock enable (the enable chain)", "Boolean"),
           Port("start", False, None, "one-cycle strobe: input codes valid", "Boolean")]
    n = plan.axes
    if n > 1:
        out[-1] = Port("start", False, None, f"one-cycle strobe: the input codes of all "
                       f"{n} axes written", "Boolean")
        out.append(Port("in_we", False, None, "write the input codes below as axis "
                        "in_axis's (one axis per enabled cycle)", "Boolean"))
        out.append(Port("in_axis", False, plan.aw, f"axis 0..{n - 1} the input codes are "
                        "for", labview_fxp(Word(plan.aw, False, 0))))
    for i in nl.inputs:
        out.append(Port(i.name, False, i.word.width, i.doc or "input code",
                        labview_fxp(i.word)))
    if n > 1:
        out.append(Port("out_axis", False, plan.aw, f"axis 0..{n - 1} whose output "
                        "codes and flags the outputs show", labview_fxp(Word(plan.aw,
                                                                            False, 0))))
    out.append(Port("done", True, None, f"high for one enabled cycle, "
                    f"{plan.axes_latency} cycles after start: outputs valid", "Boolean"))
    for o in nl.outputs:
        w = nl.cell(o).out
        out.append(Port(o, True, w.width, nl.cell(o).doc or "output code",
                        labview_fxp(w)))
    for fp in flag_ports(nl):
        hi = fp.lo + fp.width - 1
        out.append(Port(fp.name, True, fp.width, f"sticky overflow flags of cells "
                        f"{fp.lo}..{hi} (bit j: cell {fp.lo}+j saturated or wrapped)",
                        labview_fxp(Word(fp.width, False, 0))))
    return out


def code_ranges(nl: Netlist) -> list[tuple[str, int, int]]:
    """(port, lowest, highest code) of every input and output code (testbench checks)."""
    words = [(i.name, i.word) for i in nl.inputs] + [(o, nl.cell(o).out)
                                                      for o in nl.outputs]
    return [(name, w.raw_min, w.raw_max) for name, w in words]


def about(plan: PlanView) -> list[str]:
    """The header text of the generated HDL (templates/hdl/about.txt.j2): timing, the
    datapath's sharing, the interface's ports."""
    o, L = plan.opts, plan.latency
    regs = plan.sched.register_widths if plan.shared else []
    text = render(
        "hdl/about.txt.j2", axes=plan.axes, S=plan.S, L=L, ii=plan.ii, LN=plan.axes_latency,
        ns=f"{L * 1e9 / o.clock_hz:g}", ns_axes=f"{plan.axes_latency * 1e9 / o.clock_hz:g}",
        mhz=f"{o.clock_hz / 1e6:g}", khz=f"{o.clock_hz / L / 1e3:.0f}",
        period_cycles=o.period_cycles, max_levels=plan.sched.max_levels,
        const_mult=o.const_mult, shift_adds=plan.shift_adds,
        adders=sum(s.adders for s in plan.shift_adds.values()),
        shift_add_lines=textwrap.wrap(", ".join(plan.shift_adds), 92),
        shared=plan.shared, n_units=len(plan.units), dsp48e=plan.sched.dsp48e if plan.shared else 0,
        units=", ".join(f"{u.name} {u.a_width}x{u.b_width} ({len(u.issues)} products)"
                        for u in plan.units),
        n_regs=len(regs), reg_bits=sum(regs), state_words=1 << plan.aw,
        output_words=2 << plan.aw, ports=ports(plan))
    return text.splitlines()


def check_identifiers(plan: PlanView) -> None:
    """Every emitted identifier is distinct, ignoring case (VHDL): prefixes + node names."""
    nl = plan.nl
    names = ["ph", "done_r", "primed", "sticky", "busy", "accept",
             *(p.name for p in ports(plan))]
    if plan.axes > 1:
        names += [*AXES_SIGNALS, *(f"ax_{k}" for k in range(1, plan.S + 1)),
                  *(f"pv_{k}" for k in range(plan.S + 1))]
        names += [f"{pre}_{i.name}" for i in nl.inputs for pre in ("im", "mi")]
        names += [f"{pre}_{r.name}" for r in nl.registers for pre in ("sm", "ms")]
        names += [f"{pre}_{o}" for o in nl.outputs for pre in ("om", "y")]
        names += [f"sticky_{a}" for a in range(plan.axes)]
        names += [f"at_{k}_{a}" for k in range(1, plan.S + 1) for a in range(plan.axes)]
        names += [f"KA_{k.name}_{a}" for k in nl.per_axis for a in range(len(k.axis_raws))]
        names += sorted({r.ident for cp in plan.cells for r in cp.reads
                         if r.ident.startswith("KS_")})
    names += [f"r_{i.name}" for i in nl.inputs] + [f"K_{k.name}" for k in nl.consts]
    names += [f"s_{r.name}" for r in nl.registers] + [f"o_{o}" for o in nl.outputs]
    names += [p.ident for p in plan.primed]
    names += [plan.register_name(k) for k in range(len(plan.sched.registers or ()))]
    for u in plan.units:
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


def primed_first_read_by(plan: PlanView) -> dict[str, list[PrimedRead]]:
    """Per cell, the primed-register value wires it is the first to read (declare them
    right before it: their source is computed earlier in the evaluation order)."""
    out: dict[str, list[PrimedRead]] = {}
    seen: set[str] = set()
    for cp in plan.cells:
        for r in cp.reads:
            pr = plan.primed_read(r.ident)
            if pr is not None and pr.ident not in seen:
                out.setdefault(cp.name, []).append(pr)
                seen.add(pr.ident)
    return out
