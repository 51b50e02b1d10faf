"""The axis schedule of a datapath of several axes (``[axes] n``): which stage reads each
register and input, when an axis's state is loaded, which registered values are dead, every
register's occupancy per axis and from it the axis interval II."""

from __future__ import annotations

from ..netlist.netlist import Register
from .hdl_parts import PlanView, Src


def state_reads(plan: PlanView, reg: str) -> list[int]:
    """The stages that read state register ``reg`` (as itself or as a primed value)."""
    out = []
    for cp in plan.cells:
        at = cp.product_stage if cp.product_stage is not None else cp.stage
        for o, r in zip(cp.cell.operands, cp.reads, strict=True):
            if o.src == reg and r.how in (Src.STATE, Src.PRIMED):
                out.append(at)
    return out


def state_load_stage(plan: PlanView, reg: Register) -> int | None:
    """Several axes: the stage whose end loads the working register ``s_<reg>`` from the
    axis's state memory (0: as the axis enters) — just before its first read, and no
    later than its source's stage (the memory takes the new value there); None: never
    read."""
    reads = state_reads(plan, reg.name)
    if not reads:
        return None
    return max(0, min(min(reads) - 1, plan.sched.stage_of(reg.src)))


def axis_const_reads(plan: PlanView) -> dict[str, list[int]]:
    """Per per-axis constant, the stages that read it (each reads it through a multiplexer
    of the axes' values, driven by that stage's axis index)."""
    out: dict[str, list[int]] = {k.name: [] for k in plan.nl.per_axis}
    for cp in plan.cells:
        at = cp.product_stage if cp.product_stage is not None else cp.stage
        for o in cp.cell.operands:
            if o.src in out and at not in out[o.src]:
                out[o.src].append(at)
    return {k: sorted(v) for k, v in out.items()}


def input_reads(plan: PlanView, name: str) -> list[int]:
    return [cp.product_stage if cp.product_stage is not None else cp.stage
            for cp in plan.cells for o in cp.cell.operands if o.src == name]


def dead_values(plan: PlanView) -> set[str]:
    """Several axes: the registered cells whose register nothing reads any more (their
    value went to the state memory in its own stage): their register is not written."""
    occ_reads = {r.ident for cp in plan.cells for r in cp.reads}
    occ_reads |= {p.src for p in plan.primed}
    occ_reads |= {f"n_{o}" for o in plan.nl.outputs}
    return {cp.name for cp in plan.cells if cp.registered and cp.n not in occ_reads}


def occupancy(plan: PlanView) -> dict[str, list[tuple[int, int]]]:
    """Per register of the datapath, the (write stage, last read stage) of every value it
    holds for one axis (the axis schedule's lifetimes; stage 0: as the axis enters)."""
    nl, S = plan.nl, plan.S
    reads: dict[str, list[int]] = {}

    def rd(ident: str, k: int) -> None:
        reads.setdefault(ident, []).append(k)
    for cp in plan.cells:
        at = cp.product_stage if cp.product_stage is not None else cp.stage
        for r in cp.reads:
            pr = plan.primed_read(r.ident) if r.how is Src.PRIMED else None
            if pr is not None:
                rd(pr.src, at)
            elif r.how is not Src.PRIMED:
                rd(r.ident, at)
        if cp.product_stage is not None:
            rd(cp.exact_src, cp.stage)
    for o in nl.outputs:  # into the output memory at the last stage
        if plan.sched.stage_of(o) < S:
            rd(f"n_{o}", S)
    out: dict[str, list[tuple[int, int]]] = {}
    for i in nl.inputs:
        rs = input_reads(plan, i.name)
        if rs:
            out[f"r_{i.name}"] = [(0, max(rs))]
    for reg in nl.registers:
        k0 = state_load_stage(plan, reg)
        if k0 is not None:
            out[f"s_{reg.name}"] = [(k0, max(state_reads(plan, reg.name)))]
    for cp in plan.cells:
        if cp.product_stage is not None and (not plan.shared or cp.name in plan.shift_adds):
            out[cp.p] = [(cp.product_stage, cp.stage)]
        if not cp.registered or f"n_{cp.name}" not in reads:
            continue  # several axes: a value read by nothing is not written (dead_values)
        last = max(reads[f"n_{cp.name}"])
        held = plan.value_register(cp.name)
        key = cp.n if held is None else held[0]
        out.setdefault(key, []).append((cp.stage, last))

    for u in plan.units:  # the product register: the stage after each issue
        out[f"up_{u.name}"] = [(st, st + 1) for _, st, _, _ in u.issues]
    assert all(0 <= w <= e <= S for v in out.values() for w, e in v)
    return out


def axis_interval(plan: PlanView) -> int:
    """The smallest II (cycles between two axes entering) at which axes overlap safely: every
    register's occupied cycles (write stage, last read] of all its values distinct modulo II
    (no axis overwrites a value another still reads), and on the shared datapath every unit's
    issue stages distinct modulo II (no two axes on one multiplier in a cycle). At most the
    latency L (one axis after the other)."""
    occ = occupancy(plan)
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


def axes_fit(period: int, latency: int, ii: int) -> int:
    """The axes a datapath of latency L serves in one period of P cycles, one entering every
    II cycles: (P − L) // II + 1 (0 when L > P; [axes] n takes at most MAX_AXES of them)."""
    return (period - latency) // ii + 1 if period >= latency else 0
