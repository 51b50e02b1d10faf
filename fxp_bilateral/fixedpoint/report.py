"""The design report: every node's type, modes, range and overflow margin; constants and
their quantization errors; products and their DSP48E mapping."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from ..model.graph import Op
from ..netlist.dsp import DSP48E_BUDGET, dsp48e_total, products
from ..netlist.lowering import lower
from ..netlist.schedule import schedule
from ..netlist.share import shared_schedule
from .design import Design

if TYPE_CHECKING:
    from ..pipeline import Pipeline


def margin_bits(d: Design, name: str, lo: float, hi: float) -> float | None:
    """log2 of (type limit / observed magnitude): bits of headroom before overflow."""
    t = d.fx(name)
    mag = max(abs(lo), abs(hi))
    if mag == 0:
        return None
    lim = float(t.max_value) if hi >= -lo else -float(t.min_value)
    return math.log2(lim / mag) if lim > 0 else -math.inf


def design_report(pipe: Pipeline, with_fixed: bool = True) -> dict[str, Any]:
    """The design of a pipeline: types, modes, ranges and margins per node (float ranges,
    and the fixed-point closed loops' ranges and overflows when ``with_fixed``)."""
    d = pipe.design
    nl = lower(d)
    fr = pipe.float_ranges
    xr: dict[str, tuple[float, float]] = {}
    overflow_total = None
    by_node: dict[str, int] = {}
    if with_fixed:
        res = pipe.fixed_runs()
        xr = pipe.fixed_ranges
        overflow_total = 0
        for r in res:
            for n, c in zip(d.graph.quantized, r.overflow_counts, strict=True):
                if c:
                    by_node[n.name] = by_node.get(n.name, 0) + int(c)
                    overflow_total += int(c)
    nodes = []
    for n in d.graph:
        if n.op is Op.DELAY:
            continue
        if d.graph.is_boolean(n.name):  # one bit, no type, no range
            nodes.append({"name": n.name, "op": n.op.value, "group": n.group,
                          "type": "Boolean", "doc": n.doc})
            continue
        t = d.types[n.name]
        row: dict[str, Any] = {"name": n.name, "op": n.op.value, "group": n.group,
                               "type": str(t.fx), "ap_type": t.fx.ap_type(t.rnd, t.ovf)}
        if n.quantizes:
            row["round"], row["overflow"] = t.rnd.value, t.ovf.value
        if n.op not in (Op.CONST, Op.TABLE):
            lo, hi = fr[n.name]
            row["float_range"] = [lo, hi]
            m = margin_bits(d, n.name, lo, hi)
            row["margin_bits"] = None if m is None else round(m, 3)
            if n.name in xr:
                row["fixed_range"] = list(xr[n.name])
                mf = margin_bits(d, n.name, *xr[n.name])
                row["fixed_margin_bits"] = None if mf is None else round(mf, 3)
            if n.quantizes and with_fixed:
                row["overflow_count"] = by_node.get(n.name, 0)
        row["doc"] = n.doc
        nodes.append(row)
    consts = []
    for n in d.graph.consts:
        assert n.value is not None
        err, rel = d.const_error(n.name)
        ft = d.fx(n.name)
        consts.append({"name": n.name, "value": n.value, "type": str(ft),
                       "raw": d.const_raw[n.name],
                       "quantized": float(d.const_raw[n.name] * ft.lsb),
                       "abs_error": err, "rel_error": rel})
    for n in d.graph.tables:
        assert n.table is not None
        err, rel = d.const_error(n.name)
        ft = d.fx(n.name)
        consts.append({"name": n.name, "value": max(n.table, key=abs), "type": str(ft),
                       "raw": list(d.table_raw[n.name]), "entries": len(n.table),
                       "quantized": float(max(d.table_raw[n.name], key=abs) * ft.lsb),
                       "abs_error": err, "rel_error": rel})
    prods = [{"node": p.node, "a": p.a, "b": p.b, "width_a": p.wa, "width_b": p.wb,
              "const_operand": p.const_operand, "dsp48e": p.dsp48e, "fits_one_dsp48e": p.fits_one}
             for p in products(nl)]
    hw = pipe.cfg.params.hardware
    sched = (shared_schedule(nl, hw.dsp, hw.max_levels, pipe.target_options.period_cycles)
             if hw.dsp > 0 else schedule(nl, hw.max_levels))
    out: dict[str, Any] = {
        "design_hash": d.hash,
        "hdl_latency_cycles": sched.latency,
        "hdl_stages": sched.stages,
        "hdl_max_levels": sched.max_levels,
        "hdl_units": len(sched.units) if sched.units is not None else 0,
        "hdl_dsp48e": sched.dsp48e if sched.dsp48e is not None else dsp48e_total(nl),
        "engine": "int64" if nl.fits_int64 else "python-int",
        "max_exact_bits": nl.max_work_bits,
        "dsp48e_total": dsp48e_total(nl),
        "dsp48e_budget": DSP48E_BUDGET,
        "products_fitting_one_dsp48e": sum(1 for p in products(nl) if p.fits_one),
        "products": prods,
        "constants": consts,
        "nodes": nodes,
    }
    if with_fixed:
        out["overflow_count"] = overflow_total
        out["overflow_by_node"] = by_node
    return out


def format_design(rep: dict[str, Any]) -> str:
    lines = [f"design {rep['design_hash']}  engine {rep['engine']}  widest exact intermediate "
             f"{rep['max_exact_bits']} bits"]
    lines.append("")
    lines.append(f"{'node':10s} {'op':6s} {'type':12s} {'round/overflow':20s} "
                 f"{'float range':>24s} {'margin':>7s} {'ovf':>5s}")
    for n in rep["nodes"]:
        if n["op"] in ("const", "table"):
            continue
        rng = n.get("float_range")
        rs = f"[{rng[0]:+.3e}, {rng[1]:+.3e}]" if rng else ""
        m = n.get("margin_bits")
        ms = "" if m is None else f"{m:6.2f}b"
        modes = f"{n['round']}/{n['overflow']}" if "round" in n else ""
        ov = str(n.get("overflow_count", ""))
        lines.append(f"{n['name']:10s} {n['op']:6s} {n['type']:12s} {modes:20s} {rs:>24s} "
                     f"{ms:>7s} {ov:>5s}")
    lines.append("")
    lines.append(f"{'constant':10s} {'type':12s} {'value':>14s} {'quantized':>14s} "
                 f"{'rel err':>10s}")
    for c in rep["constants"]:
        lines.append(f"{c['name']:10s} {c['type']:12s} {c['value']:14.8g} "
                     f"{c['quantized']:14.8g} {c['rel_error']:10.2e}")
    lines.append("")
    lines.append(f"{'product':10s} {'operands':24s} {'widths':>8s} {'DSP48E':>7s}")
    for p in rep["products"]:
        ops = f"{p['a']} x {p['b']}"
        lines.append(f"{p['node']:10s} {ops:24s} {p['width_a']:>3d}x{p['width_b']:<4d} "
                     f"{p['dsp48e']:>7d}" + {0: "  (by ±2^k: a shift)", 1: ""}.get(
                         p["dsp48e"], "  (> 25x18)"))
    lines.append(f"DSP48E total {rep['dsp48e_total']} of {rep['dsp48e_budget']} (Virtex-5 LX30); "
                 f"{rep['products_fitting_one_dsp48e']} of {len(rep['products'])} products fit "
                 "one DSP48E (25x18 signed) or none (a shift)")
    arch = ("fully parallel" if not rep["hdl_units"] else
            f"{rep['hdl_units']} shared multiplier unit(s), {rep['hdl_dsp48e']} DSP48E")
    lines.append(f"HDL datapath ({arch}): latency {rep['hdl_latency_cycles']} cycles, "
                 f"{rep['hdl_stages']} stages of at most {rep['hdl_max_levels']} logic levels")
    if "overflow_count" in rep:
        s = f"overflows in the fixed-point closed loop of all scenarios: {rep['overflow_count']}"
        if rep["overflow_by_node"]:
            s += " (" + ", ".join(f"{k} {v}" for k, v in rep["overflow_by_node"].items()) + ")"
        lines.append(s)
    return "\n".join(lines)
